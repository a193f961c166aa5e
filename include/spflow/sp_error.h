/* spflow: error codes and the caller-supplied error record.
 *
 * Every engine call returns an int: SP_OK (0) or a negative SP_E* code.
 * Calls that can fail before a handle exists (parsing, creation) fill a
 * caller-owned sp_error; later calls report through sp_sim_errmsg().
 */
#ifndef SPFLOW_SP_ERROR_H
#define SPFLOW_SP_ERROR_H

#ifdef __cplusplus
extern "C" {
#endif

#if defined(SP_BUILDING_LIBRARY) && defined(__GNUC__)
#define SP_API __attribute__((visibility("default")))
#else
#define SP_API
#endif

/* The list of error codes, once: generates the enum, the names and texts. */
#define SP_ERRNO_MAP(XX)                                                                           \
  XX(EINVAL, -1, "invalid argument or specification")                                              \
  XX(ENOMEM, -2, "out of memory")                                                                  \
  XX(EIO, -3, "input/output error")                                                                \
  XX(EFFTW, -4, "FFTW planning failed")                                                            \
  XX(EHDF5, -5, "HDF5 error")                                                                      \
  XX(ENUMERIC, -6, "numerical blow-up (NaN or overflow)")                                          \
  XX(ECANCELED, -7, "cancelled")                                                                   \
  XX(ESTATE, -8, "internal state error")                                                           \
  XX(ENOTSUP, -9, "not supported")                                                                 \
  XX(EJSON, -10, "malformed JSON")

enum sp_errno {
  SP_OK = 0,
#define SP__XX(name, val, txt) SP_##name = (val),
  SP_ERRNO_MAP(SP__XX)
#undef SP__XX
};

/* Error record filled by the engine; owned by the caller. */
typedef struct sp_error {
  int code;        /* SP_OK or a negative SP_E* code */
  char field[128]; /* dotted or JSON-pointer name of the offending field, "" if none */
  char msg[512];   /* human-readable: field, rule and value received */
} sp_error;

/* Static name ("EINVAL") and text of a code; never NULL. */
SP_API const char *sp_err_name(int code);
SP_API const char *sp_strerror(int code);

#ifdef __cplusplus
}
#endif
#endif
