/* Bit-for-bit comparison of two simulations' complete states (tests that
 * see the engine's internals, sim.h). */
#ifndef SPFLOW_SIM_COMPARE_H
#define SPFLOW_SIM_COMPARE_H

#include <string.h>

#include "sim.h"

/* Compare the complete states of two simulations bit for bit. */
static inline int same_state(const sp_sim *a, const sp_sim *b) {
  if (a->step != b->step || a->time != b->time || a->np != b->np) return 0;
  for (int d = 0; d < 3; d++)
    if (memcmp(a->fl.uk[d], b->fl.uk[d], a->fl.g.ncplx * sizeof(sp_cplx))) return 0;
  const size_t n3 = (size_t)a->np * 3 * sizeof(double);
  if (memcmp(a->pos, b->pos, n3) || memcmp(a->vel, b->vel, n3) || memcmp(a->omg, b->omg, n3) ||
      memcmp(a->q, b->q, n3 / 3 * 4) || memcmp(a->fh, b->fh, n3) || memcmp(a->th, b->th, n3) ||
      memcmp(a->vel_old, b->vel_old, n3) || memcmp(a->fr_old, b->fr_old, n3) ||
      memcmp(a->img, b->img, (size_t)a->np * 3 * sizeof *a->img))
    return 0;
  return 1;
}

#endif
