/* spflow engine: the simulation object (shared by sim.c and run.c). */
#ifndef SPFLOW_SP_SIM_H
#define SPFLOW_SP_SIM_H

#include "sp_core.h"

#define SP_MAX_OBS 256

struct sp_sim {
  sp_params p;      /* copy of the caller's parameters (owned) */
  char errmsg[512]; /* message of the last failure */
  int threads;

  sp_grid g;
  sp_fft *fft;
  double nu, dt, time;
  int64_t step;

  /* fluid: solenoidal spectral velocity (state) and work fields */
  sp_cplx *uk[3];
  double *ur[3];   /* real velocity: u^n, then u*, then u* + f */
  sp_cplx *nk[3];  /* nonlinear term (advection only) */
  double *wr;      /* real work field */
  sp_cplx *wc;     /* complex work field */
  double *phisum;  /* sum_i phi_i at the current positions */
  double ke_sum, div_sum; /* spectral sums of the current u_k (see fluid.c) */

  /* particles, arrays of np (x3 / x4) */
  int64_t np;
  int32_t *spec, *img;
  double *rad, *mass, *inertia;
  int *fixed;
  double *pos, *vel, *omg, *q;
  double *vel_old, *omg_old, *qdot_old; /* previous step, for AB2 */
  double *fr, *tr, *fr_old, *tr_old;    /* other (non-hydrodynamic) forces/torques */
  double *fh, *th;                      /* hydrodynamic force and torque of the last step */
  double epot;                          /* pair energy at the current positions */
  sp_stencil_shape shape[SP_MAX_SPECIES];
  sp_stencil_entry *ent; /* stencil entries, particle i at ent + ent_off[i] */
  int64_t *ent_off;
  int *ent_n;
  sp_celllist *cl;
  sp_lj lj;
  sp_rng rng;

  /* observables */
  int nobs;
  char *obs_names[SP_MAX_OBS];
};

#endif
