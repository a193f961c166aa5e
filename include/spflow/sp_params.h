/* spflow: the parameters of one simulation, as a plain value struct.
 *
 * The struct mirrors the job document (docs/job-spec.md, schema
 * spflow/job/1) field by field; the names in comments are the JSON keys.
 * It is filled either by sp_spec_parse() (sp_spec.h) or by hand starting
 * from sp_params_default().  The only pointer member is
 * particles.init.user, owned by the struct: release it with
 * sp_params_free() and copy with sp_params_copy().
 *
 * Units are lattice units as in KAPSEL: length in mesh.dx, time in
 * rho dx^2 / eta, elementary charge e = 1.
 */
#ifndef SPFLOW_SP_PARAMS_H
#define SPFLOW_SP_PARAMS_H

#include <stdint.h>

#include "sp_error.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SP_MAX_SPECIES 16

typedef enum sp_mode {
  SP_MODE_NAVIER_STOKES = 0, /* "navier_stokes" */
  SP_MODE_SHEAR = 1,         /* "shear" */
  SP_MODE_ELECTROLYTE = 2    /* "electrolyte" */
} sp_mode;

typedef enum sp_motion { SP_MOTION_FREE = 0, SP_MOTION_FIXED = 1 } sp_motion;
typedef enum sp_lj_powers { SP_LJ_12_6 = 0, SP_LJ_24_12 = 1, SP_LJ_36_18 = 2 } sp_lj_powers;
typedef enum sp_lj_truncate {
  SP_LJ_REPULSIVE = 0,  /* cut at the potential minimum (WCA-like) */
  SP_LJ_ATTRACTIVE = 1, /* full potential, cut at 2.5 sigma */
  SP_LJ_NONE = 2        /* no pair force */
} sp_lj_truncate;
typedef enum sp_init_type {
  SP_INIT_RANDOM = 0,
  SP_INIT_RANDOM_WALK = 1,
  SP_INIT_FCC = 2,
  SP_INIT_BCC = 3,
  SP_INIT_USER = 4
} sp_init_type;
typedef enum sp_field_type { SP_FIELD_NONE = 0, SP_FIELD_DC = 1, SP_FIELD_AC = 2 } sp_field_type;
typedef enum sp_init_profile { SP_PROFILE_UNIFORM = 0, SP_PROFILE_PB = 1 } sp_init_profile;
typedef enum sp_shear_method { SP_SHEAR_WALLS = 0, SP_SHEAR_LEES_EDWARDS = 1 } sp_shear_method;
/* particles.coupling: how the rigidity constraint relaxes the fluid in the
 * interface (engine/sim.c) */
typedef enum sp_coupling {
  SP_COUPLING_RELAXATION = 0, /* "relaxation": fixed relaxation time, converges as dt -> 0 */
  SP_COUPLING_KAPSEL = 1      /* "kapsel": u <- u + phi (u_p - u) once per step (KAPSEL) */
} sp_coupling;
/* electrolyte.self_force: where the Coulomb force on a particle's own
 * smoothed charge acts (engine/electrolyte.c) */
typedef enum sp_self_force {
  SP_SELF_FORCE_PARTICLE = 0, /* "particle": on the particle directly (default) */
  SP_SELF_FORCE_FLUID = 1     /* "fluid": on the fluid, handed over by the coupling (KAPSEL) */
} sp_self_force;

/* thermal.method: how the thermal fluctuations enter (engine/core/thermal.c) */
typedef enum sp_thermal_method {
  SP_THERMAL_FH = 0 /* "fluctuating_hydrodynamics": Landau-Lifshitz random stress in the fluid */
} sp_thermal_method;

/* gravity.direction: axis 0..2 and sign */
/* resources.backend: where the job daemon runs the job */
typedef enum sp_backend { SP_BACKEND_LOCAL = 0, SP_BACKEND_SLURM = 1 } sp_backend;

typedef enum sp_direction {
  SP_DIR_MX = 0, /* "-x" */
  SP_DIR_MY = 1, /* "-y" (default) */
  SP_DIR_MZ = 2, /* "-z" */
  SP_DIR_PX = 3, /* "+x" */
  SP_DIR_PY = 4, /* "+y" */
  SP_DIR_PZ = 5  /* "+z" */
} sp_direction;

/* output.fields bits */
enum {
  SP_OUT_VELOCITY = 1 << 0,
  SP_OUT_PHI = 1 << 1,
  SP_OUT_PRESSURE = 1 << 2,
  SP_OUT_CHARGE = 1 << 3,
  SP_OUT_POTENTIAL = 1 << 4,
  SP_OUT_IONS = 1 << 5
};
/* output.formats bits */
enum { SP_FMT_HDF5 = 1 << 0, SP_FMT_VTK = 1 << 1 };

typedef struct sp_species {
  int64_t count;      /* species[].count, >= 0 */
  double mass_ratio;  /* rho_p / rho, default 1 */
  double charge;      /* surface charge Z in units of e, default 0 */
  double radius;      /* per-species radius; 0 in the struct = particles.radius */
  double force[3];    /* constant external force on each particle, lab frame */
  double torque[3];   /* constant external torque on each particle, lab frame */
  int motion;         /* sp_motion: free or fixed (prescribed velocity/omega) */
  double velocity[3]; /* prescribed velocity when fixed (and initial velocity) */
  double omega[3];    /* prescribed angular velocity when fixed */
} sp_species;

typedef struct sp_user_particle {
  double r[3];     /* position */
  double v[3];     /* initial velocity, default 0 */
  double omega[3]; /* initial angular velocity, default 0 */
} sp_user_particle;

typedef struct sp_params {
  char name[129]; /* name: label, <= 128 chars, default "" */
  int mode;       /* sp_mode, required */

  struct {
    int n[3];  /* mesh.n: grid points per axis, each even, 8..1024 */
    double dx; /* mesh.dx: grid spacing, default 1 */
  } mesh;

  struct {
    double rho;      /* fluid.rho, default 1 */
    double eta;      /* fluid.eta, default 1 */
    int advection;   /* fluid.advection, default 1; 0 = Stokes approximation */
    int fix_cell[3]; /* fluid.fix_cell: zero the mean velocity per axis */
  } fluid;

  struct {
    double rate; /* shear.rate S: imposed v_x = S (L_y/2 - y) (walls), S (y - L_y/2) (LE) */
    int method;  /* sp_shear_method */
    /* shear.oscillation (present: oscillating = 1): strain
     * gamma(t) = S t + strain_amplitude sin(2 pi frequency t) */
    int oscillating;
    double strain_amplitude, frequency;
  } shear;

  struct {
    double kT;                 /* electrolyte.kT, default 1 */
    double dielectric;         /* electrolyte.dielectric, default 1 */
    int init_profile;          /* sp_init_profile */
    int self_force;            /* sp_self_force, default particle */
    int has_salt;              /* electrolyte.salt is an object (not null) */
    double salt_valence[2];    /* salt.valence [z+, z-], default [1,-1] */
    double salt_onsager[2];    /* salt.onsager [G+, G-], default [1,1] */
    double salt_debye_length;  /* salt.debye_length, required with salt */
    double counterion_valence; /* counterion.valence (magnitude), default 1 */
    double counterion_onsager; /* counterion.onsager, default 1 */
    int field_type;            /* sp_field_type; NONE when field is null */
    double field_E[3];         /* field.E amplitude */
    double field_frequency;    /* field.frequency (ac) */
  } electrolyte;

  struct {
    int nspecies;  /* number of entries in species[]; 0 = no particles */
    double radius; /* particles.radius a */
    double xi;     /* particles.xi interface thickness */
    sp_species species[SP_MAX_SPECIES];
    int rotation; /* particles.rotation, default 1 */
    int coupling; /* sp_coupling, default relaxation */
    struct {
      double epsilon; /* lj.epsilon, default 1 */
      int powers;     /* sp_lj_powers, default 12:6 */
      int truncate;   /* sp_lj_truncate, default repulsive */
    } lj;
    struct {
      int type;               /* sp_init_type, default random */
      int64_t iterations;     /* init.iterations (random_walk), default 100 */
      int64_t nuser;          /* entries in user[] */
      sp_user_particle *user; /* init.particles; owned by this struct */
    } init;
  } particles;

  struct {
    double g;      /* gravity.g >= 0, default 0 */
    int direction; /* sp_direction, default -y */
  } gravity;

  struct {
    double kT;  /* thermal.kT >= 0, default 0 = no fluctuations */
    int method; /* sp_thermal_method, default fluctuating_hydrodynamics */
  } thermal;

  struct {
    int dt_auto;   /* time.dt == "auto" */
    double dt;     /* time.dt when manual */
    double factor; /* time.factor in (0, 2], default 1 */
  } time;

  int64_t steps; /* steps: the run ends at this step number */

  struct {
    int64_t every;             /* steps between snapshots; 0 = max(1, steps/100) */
    int fields;                /* SP_OUT_* bits, default velocity|phi */
    int formats;               /* SP_FMT_* bits, default hdf5 */
    int64_t checkpoint_every;  /* -1 = default 10*every; 0 = only at the end */
    int64_t observables_every; /* default 1 */
    int64_t particles_every;   /* H5MD particle frames; -1 = default every; 0 = none */
    double average_from;       /* summary window: [0, 1) fraction of steps, >= 1 step; 0.25 */
    int compression;           /* HDF5 deflate level 0-9 (with shuffle), 0 = off; default 4 */
  } output;

  uint64_t seed; /* seed, default 1 */

  /* resources: where and how the job runs, not physics (a resume may change
   * it).  The job daemon reads it; spflow run uses only threads. */
  struct {
    int present;        /* the object was given */
    int backend;        /* sp_backend, default local (the daemon's default when absent) */
    int ranks;          /* MPI ranks >= 1, <= min(nx, ny); default 1 */
    int threads;        /* threads per rank; 0 = the engine's default */
    int nodes;          /* nodes >= 1, <= ranks; default 1 */
    int64_t walltime;   /* seconds; 0 = the daemon's or the partition's limit */
    char partition[64]; /* Slurm partition; "" = the daemon's default */
  } resources;
} sp_params;

/* Whether the box has walls at y = 0 and y = L_y (mode shear, method
 * "walls"); otherwise every axis is periodic (Lees-Edwards: sheared
 * periodic in y). */
static inline int sp_params_walls(const sp_params *p) {
  return p->mode == SP_MODE_SHEAR && p->shear.method == SP_SHEAR_WALLS;
}

/* Defaults of every optional field; required fields are zero (mode is
 * navier_stokes, mesh.n and steps are 0 and must be set). */
SP_API sp_params sp_params_default(void);

/* Release the owned members of *p (safe on a default or zeroed struct). */
SP_API void sp_params_free(sp_params *p);

/* Deep copy src into *dst (dst is overwritten, not freed first).
 * Returns SP_OK or SP_ENOMEM (then *dst holds no owned memory). */
SP_API int sp_params_copy(sp_params *dst, const sp_params *src);

/* Total number of particles over all species. */
SP_API int64_t sp_params_nparticles(const sp_params *p);

/* Radius of species s (its own or particles.radius). */
SP_API double sp_params_species_radius(const sp_params *p, int s);

#ifdef __cplusplus
}
#endif
#endif
