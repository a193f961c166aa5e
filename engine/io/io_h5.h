/* spflow engine: HDF5 helpers shared by io_hdf5.c (which defines them) and
 * io_ckpt.c.  Private to io/: nothing outside this folder sees HDF5. */
#ifndef SPFLOW_IO_H5_H
#define SPFLOW_IO_H5_H

#include <hdf5.h>

#include "io.h"

/* The process-wide HDF5 lock with the caller's automatic error handler
 * saved and restored around it (io_hdf5.c, "Concurrency"). */
typedef struct sp__h5_guard {
  H5E_auto2_t func; /* the caller's automatic error handler, restored on unlock */
  void *data;
} sp__h5_guard;

void sp__h5_lock(sp__h5_guard *g);
void sp__h5_unlock(sp__h5_guard *g);
int sp__h5_fail(sp_error *err, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
void sp__h5_close(hid_t *id);
hid_t sp__h5_fapl(void);
int sp__h5_attr_str(hid_t obj, const char *name, const char *val);
int sp__h5_attr_read_str(hid_t obj, const char *name, char **out);

#endif
