/* spflow engine: the job document (schema spflow/job/1) -> sp_params.
 *
 * Source: shared design job-spec.md (every key, type, default and rule
 * below comes from its tables) and style.md rules 16-19.
 *
 * One descriptor table (sp__spec_root, below) drives
 *   - the defaults (sp_params_default),
 *   - the strict parser (sp_spec_parse): unknown keys, duplicate keys, wrong
 *     types, non-finite numbers, non-integral or > 2^53 integers, values out
 *     of range, missing required keys, enum values not in the list, strings
 *     too long, sections for another mode; every error of the document is
 *     collected with its JSON Pointer, a rule id and a message that names the
 *     rule and the value received,
 *   - the per-field checks of a typed struct (sp_params_validate),
 *   - the resolved echo and the JSON Schema (params_json.c).
 * Cross-field rules (sizes vs box, packing, electrolyte, ...) and derived
 * quantities live in params_check.c.
 *
 * Rule ids (sp_spec_error.rule): parse (malformed JSON; pointer ""), type,
 * finite, integer (not whole, or beyond 2^53), even, range, enum, unique
 * (repeated entry of a list), schema (wrong schema id), length, items
 * (array size), unknown, duplicate, required, condition (key not allowed
 * here: section for another mode, ...); from params_check.c: resolution,
 * box, channel, count, overlap, packing, mode, neutrality, stability.
 *
 * Conventions of the parser that the spec leaves open:
 *   - a top-level "derived" object (written by sp_spec_to_json) is accepted
 *     and ignored, so the resolved echo parses back to the same params;
 *   - time.factor is accepted with a numeric dt (it is then unused), and so
 *     is init.iterations for every init.type (used only by random_walk);
 *   - sections and keys tied to a condition (shear, electrolyte,
 *     electrolyte.counterion, field.frequency, init.particles) are errors
 *     when the condition does not hold;
 *   - name is limited to 128 bytes (UTF-8), the size of sp_params.name;
 *   - the parsed struct is resolved: output.every, checkpoint_every and
 *     every species radius hold their effective values, and fix_cell y is
 *     on in mode shear.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "params.h"

/* ======================================================================
 * The table
 * ====================================================================== */

#define OFF(m) offsetof(sp_params, m)
#define SOFF(m) offsetof(sp_species, m)
#define UOFF(m) offsetof(sp_user_particle, m)
#define B_GT0                                                                                      \
  { 0, 0, SP__B_LO | SP__B_LO_OPEN }
#define B_GE0                                                                                      \
  { 0, 0, SP__B_LO }
#define B_GE1                                                                                      \
  { 1, 0, SP__B_LO }
#define B_LT0                                                                                      \
  { 0, 0, SP__B_HI | SP__B_HI_OPEN }

static const sp__enumval ev_schema[] = {{SP__SCHEMA_ID, 0, 0}, {NULL, 0, 0}};
static const sp__enumval ev_mode[] = {{"navier_stokes", SP_MODE_NAVIER_STOKES, 0},
                                      {"shear", SP_MODE_SHEAR, 0},
                                      {"electrolyte", SP_MODE_ELECTROLYTE, 0},
                                      {NULL, 0, 0}};
static const sp__enumval ev_shear_method[] = {{"walls", SP_SHEAR_WALLS, 0}, {NULL, 0, 0}};
static const sp__enumval ev_profile[] = {
    {"uniform", SP_PROFILE_UNIFORM, 0}, {"poisson_boltzmann", SP_PROFILE_PB, 0}, {NULL, 0, 0}};
static const sp__enumval ev_field[] = {
    {"dc", SP_FIELD_DC, 0}, {"ac", SP_FIELD_AC, 0}, {NULL, 0, 0}};
static const sp__enumval ev_motion[] = {
    {"free", SP_MOTION_FREE, 0}, {"fixed", SP_MOTION_FIXED, 0}, {NULL, 0, 0}};
static const sp__enumval ev_powers[] = {
    {"12:6", SP_LJ_12_6, 0}, {"24:12", SP_LJ_24_12, 0}, {"36:18", SP_LJ_36_18, 0}, {NULL, 0, 0}};
static const sp__enumval ev_truncate[] = {{"repulsive", SP_LJ_REPULSIVE, 0},
                                          {"attractive", SP_LJ_ATTRACTIVE, 0},
                                          {"none", SP_LJ_NONE, 0},
                                          {NULL, 0, 0}};
static const sp__enumval ev_init[] = {
    {"random", SP_INIT_RANDOM, 0}, {"random_walk", SP_INIT_RANDOM_WALK, 0},
    {"fcc", SP_INIT_FCC, 0},       {"bcc", SP_INIT_BCC, 0},
    {"user", SP_INIT_USER, 0},     {NULL, 0, 0}};
static const sp__enumval ev_direction[] = {
    {"-x", SP_DIR_MX, 0}, {"-y", SP_DIR_MY, 0}, {"-z", SP_DIR_MZ, 0}, {"+x", SP_DIR_PX, 0},
    {"+y", SP_DIR_PY, 0}, {"+z", SP_DIR_PZ, 0}, {NULL, 0, 0}};
static const sp__enumval ev_fields[] = {{"velocity", SP_OUT_VELOCITY, 0},
                                        {"phi", SP_OUT_PHI, 0},
                                        {"pressure", SP_OUT_PRESSURE, 0},
                                        {"charge", SP_OUT_CHARGE, SP__EV_ELECTROLYTE},
                                        {"potential", SP_OUT_POTENTIAL, SP__EV_ELECTROLYTE},
                                        {"ions", SP_OUT_IONS, SP__EV_ELECTROLYTE},
                                        {NULL, 0, 0}};
static const sp__enumval ev_formats[] = {
    {"hdf5", SP_FMT_HDF5, 0}, {"vtk", SP_FMT_VTK, 0}, {NULL, 0, 0}};

static const sp__field t_mesh[] = {
    {.key = "n",
     .type = SP__T_VEC,
     .elem = SP__T_INT,
     .store = SP__S_INT,
     .off = OFF(mesh.n),
     .n = 3,
     .b = {{8, 1024, SP__B_LO | SP__B_HI | SP__B_EVEN}},
     .flags = SP__F_REQUIRED,
     .doc = "[nx, ny, nz] grid points per axis, each even, 8..1024; powers of two are not "
            "required (KAPSEL 2^NPX)"},
    {.key = "dx",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(mesh.dx),
     .b = {B_GT0},
     .dflt = {1},
     .doc = "grid spacing (KAPSEL DX) [length]"},
    {0}};

static const sp__field t_fluid[] = {
    {.key = "rho",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(fluid.rho),
     .b = {B_GT0},
     .dflt = {1},
     .doc = "density (KAPSEL RHO) [mass/length^3]"},
    {.key = "eta",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(fluid.eta),
     .b = {B_GT0},
     .dflt = {1},
     .doc = "viscosity (KAPSEL ETA)"},
    {.key = "advection",
     .type = SP__T_BOOL,
     .store = SP__S_INT,
     .off = OFF(fluid.advection),
     .dflt = {1},
     .doc = "false = Stokes approximation (KAPSEL switch.Stokes \"w/o advection\")"},
    {.key = "fix_cell",
     .type = SP__T_VEC,
     .elem = SP__T_BOOL,
     .store = SP__S_INT,
     .off = OFF(fluid.fix_cell),
     .n = 3,
     .doc = "[x, y, z]: zero the mean velocity along each axis (KAPSEL FIX_CELL); needed for "
            "sedimentation; y is forced on in mode shear"},
    {0}};

static const sp__field t_shear[] = {
    {.key = "rate",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(shear.rate),
     .flags = SP__F_REQUIRED,
     .doc = "shear rate S; imposed profile v_x = S (L_y/2 - y) [1/time]"},
    {.key = "method",
     .type = SP__T_ENUM,
     .store = SP__S_INT,
     .off = OFF(shear.method),
     .enums = ev_shear_method,
     .dflt = {SP_SHEAR_WALLS},
     .doc = "walls: free-slip, impermeable walls at y = 0 and y = L_y with feedback forcing of "
            "the mean profile (seed paper 3.2)"},
    {0}};

static const sp__field t_salt[] = {
    {.key = "valence",
     .type = SP__T_VEC,
     .elem = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(electrolyte.salt_valence),
     .n = 2,
     .flags = SP__F_PER_ELEM,
     .b = {B_GT0, B_LT0},
     .dflt = {1, -1},
     .doc = "[z+, z-], z+ > 0 > z-"},
    {.key = "onsager",
     .type = SP__T_VEC,
     .elem = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(electrolyte.salt_onsager),
     .n = 2,
     .b = {B_GT0},
     .dflt = {1, 1},
     .doc = "[G+, G-] Onsager transport coefficients; D = kT G"},
    {.key = "debye_length",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(electrolyte.salt_debye_length),
     .b = {B_GT0},
     .flags = SP__F_REQUIRED,
     .doc = "Debye length; sets the bulk salt concentration [length]"},
    {0}};

static const sp__field t_counterion[] = {
    {.key = "valence",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(electrolyte.counterion_valence),
     .b = {B_GT0},
     .dflt = {1},
     .doc = "valence magnitude of the counter-ion (its sign is opposite to the colloid charge)"},
    {.key = "onsager",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(electrolyte.counterion_onsager),
     .b = {B_GT0},
     .dflt = {1},
     .doc = "Onsager coefficient G of the counter-ion; D = kT G"},
    {0}};

static const sp__field t_efield[] = {
    {.key = "type",
     .type = SP__T_ENUM,
     .store = SP__S_INT,
     .off = OFF(electrolyte.field_type),
     .enums = ev_field,
     .flags = SP__F_REQUIRED,
     .doc = "dc or ac"},
    {.key = "E",
     .type = SP__T_VEC,
     .elem = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(electrolyte.field_E),
     .n = 3,
     .flags = SP__F_REQUIRED,
     .doc = "[Ex, Ey, Ez] amplitude"},
    {.key = "frequency",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(electrolyte.field_frequency),
     .b = {B_GT0},
     .cond_key = "type",
     .cond_val = "ac",
     .flags = SP__F_COND_REQ | SP__F_COND_ONLY,
     .doc = "f in E(t) = E sin(2 pi f t); required for ac, not allowed for dc [1/time]"},
    {0}};

static const sp__field t_electrolyte[] = {
    {.key = "kT",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(electrolyte.kT),
     .b = {B_GT0},
     .dflt = {1},
     .doc = "thermal energy (KAPSEL kBT) [energy]"},
    {.key = "dielectric",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(electrolyte.dielectric),
     .b = {B_GT0},
     .dflt = {1},
     .doc = "permittivity epsilon (KAPSEL Dielectric_cst)"},
    {.key = "init_profile",
     .type = SP__T_ENUM,
     .store = SP__S_INT,
     .off = OFF(electrolyte.init_profile),
     .enums = ev_profile,
     .dflt = {SP_PROFILE_UNIFORM},
     .doc = "initial ion distribution"},
    {.key = "salt",
     .type = SP__T_OBJECT,
     .sub = t_salt,
     .aux = OFF(electrolyte.has_salt),
     .flags = SP__F_NULLABLE | SP__F_PRESENCE,
     .doc = "null = salt-free: only the counter-ions of the colloids"},
    {.key = "counterion",
     .type = SP__T_OBJECT,
     .sub = t_counterion,
     .cond_key = "salt",
     .cond_val = NULL,
     .flags = SP__F_COND_ONLY,
     .doc = "salt-free only: valence magnitude and Onsager coefficient of the counter-ion"},
    {.key = "field",
     .type = SP__T_OBJECT,
     .sub = t_efield,
     .aux = OFF(electrolyte.field_type),
     .flags = SP__F_NULLABLE | SP__F_PRESENCE,
     .doc = "external electric field; null = none"},
    {0}};

static const sp__field t_species[] = {
    {.key = "count",
     .type = SP__T_INT,
     .store = SP__S_I64,
     .off = SOFF(count),
     .b = {B_GE0},
     .flags = SP__F_REQUIRED,
     .doc = "number of particles of this species (KAPSEL Particle_number)"},
    {.key = "mass_ratio",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = SOFF(mass_ratio),
     .b = {B_GT0},
     .dflt = {1},
     .doc = "rho_p / rho (KAPSEL MASS_RATIO)"},
    {.key = "charge",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = SOFF(charge),
     .doc = "surface charge Z in units of e (KAPSEL Surface_charge); mode electrolyte only"},
    {.key = "radius",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = SOFF(radius),
     .b = {B_GT0},
     .flags = SP__F_RESOLVED,
     .dflt_doc = "particles.radius",
     .doc = "per-species radius (polydisperse) [length]"},
    {.key = "force",
     .type = SP__T_VEC,
     .elem = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = SOFF(force),
     .n = 3,
     .doc = "constant external force on each particle, lab frame"},
    {.key = "torque",
     .type = SP__T_VEC,
     .elem = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = SOFF(torque),
     .n = 3,
     .doc = "constant external torque on each particle, lab frame"},
    {.key = "motion",
     .type = SP__T_ENUM,
     .store = SP__S_INT,
     .off = SOFF(motion),
     .enums = ev_motion,
     .dflt = {SP_MOTION_FREE},
     .doc = "fixed: the particles move with the prescribed velocity and omega; hydrodynamic "
            "force and torque are still measured"},
    {.key = "velocity",
     .type = SP__T_VEC,
     .elem = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = SOFF(velocity),
     .n = 3,
     .doc = "prescribed velocity for fixed (initial velocity otherwise)"},
    {.key = "omega",
     .type = SP__T_VEC,
     .elem = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = SOFF(omega),
     .n = 3,
     .doc = "prescribed angular velocity for fixed"},
    {0}};

static const sp__field t_lj[] = {
    {.key = "epsilon",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(particles.lj.epsilon),
     .b = {B_GE0},
     .dflt = {1},
     .doc = "energy scale (KAPSEL EPSILON) [energy]"},
    {.key = "powers",
     .type = SP__T_ENUM,
     .store = SP__S_INT,
     .off = OFF(particles.lj.powers),
     .enums = ev_powers,
     .dflt = {SP_LJ_12_6},
     .doc = "exponents (KAPSEL LJ_powers)"},
    {.key = "truncate",
     .type = SP__T_ENUM,
     .store = SP__S_INT,
     .off = OFF(particles.lj.truncate),
     .enums = ev_truncate,
     .dflt = {SP_LJ_REPULSIVE},
     .doc = "repulsive: cut at the potential minimum; attractive: full potential cut at 2.5 "
            "sigma; none: no pair force (KAPSEL LJ_truncate ON/OFF/NONE)"},
    {0}};

static const sp__field t_user[] = {{.key = "r",
                                    .type = SP__T_VEC,
                                    .elem = SP__T_NUMBER,
                                    .store = SP__S_DBL,
                                    .off = UOFF(r),
                                    .n = 3,
                                    .flags = SP__F_REQUIRED,
                                    .doc = "position, inside the box [length]"},
                                   {.key = "v",
                                    .type = SP__T_VEC,
                                    .elem = SP__T_NUMBER,
                                    .store = SP__S_DBL,
                                    .off = UOFF(v),
                                    .n = 3,
                                    .doc = "initial velocity"},
                                   {.key = "omega",
                                    .type = SP__T_VEC,
                                    .elem = SP__T_NUMBER,
                                    .store = SP__S_DBL,
                                    .off = UOFF(omega),
                                    .n = 3,
                                    .doc = "initial angular velocity"},
                                   {0}};

static const sp__field t_init[] = {
    {.key = "type",
     .type = SP__T_ENUM,
     .store = SP__S_INT,
     .off = OFF(particles.init.type),
     .enums = ev_init,
     .dflt = {SP_INIT_RANDOM},
     .doc = "random (random sequential addition), random_walk (fcc shifted randomly), fcc, "
            "bcc, user (KAPSEL switch.INIT_distribution)"},
    {.key = "iterations",
     .type = SP__T_INT,
     .store = SP__S_I64,
     .off = OFF(particles.init.iterations),
     .b = {B_GE0},
     .dflt = {100},
     .doc = "random-walk cycles (used by random_walk only)"},
    {.key = "particles",
     .type = SP__T_ARRAY,
     .sub = t_user,
     .off = OFF(particles.init.user),
     .aux = OFF(particles.init.nuser),
     .n = 0,
     .nmax = 1 << 30,
     .stride = sizeof(sp_user_particle),
     .cond_key = "type",
     .cond_val = "user",
     .flags = SP__F_HEAP | SP__F_COND_REQ | SP__F_COND_ONLY,
     .doc = "type user only: one entry per particle, in species order"},
    {0}};

static const sp__field t_particles[] = {
    {.key = "radius",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(particles.radius),
     .b = {B_GT0},
     .flags = SP__F_REQUIRED,
     .doc = "radius a (KAPSEL A) [length]"},
    {.key = "xi",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(particles.xi),
     .b = {B_GT0},
     .flags = SP__F_REQUIRED,
     .doc = "interface thickness xi (KAPSEL A_XI); >= 2 dx in mode electrolyte [length]"},
    {.key = "species",
     .type = SP__T_ARRAY,
     .sub = t_species,
     .off = OFF(particles.species),
     .aux = OFF(particles.nspecies),
     .n = 1,
     .nmax = SP_MAX_SPECIES,
     .stride = sizeof(sp_species),
     .flags = SP__F_REQUIRED,
     .doc = "1..16 species"},
    {.key = "rotation",
     .type = SP__T_BOOL,
     .store = SP__S_INT,
     .off = OFF(particles.rotation),
     .dflt = {1},
     .doc = "solve rotational motion (KAPSEL switch.ROTATION)"},
    {.key = "lj",
     .type = SP__T_OBJECT,
     .sub = t_lj,
     .doc = "pair potential of the Lennard-Jones family, sigma = a_i + a_j"},
    {.key = "init",
     .type = SP__T_OBJECT,
     .sub = t_init,
     .doc = "initial configuration (KAPSEL switch.INIT_distribution)"},
    {0}};

static const sp__field t_gravity[] = {
    {.key = "g",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(gravity.g),
     .b = {B_GE0},
     .doc = "acceleration (KAPSEL gravity.G); force on particle i: g rho (rho_p/rho - 1) V_i "
            "along direction [length/time^2]"},
    {.key = "direction",
     .type = SP__T_ENUM,
     .store = SP__S_INT,
     .off = OFF(gravity.direction),
     .enums = ev_direction,
     .dflt = {SP_DIR_MY},
     .doc = "direction gravity points to"},
    {0}};

static const sp__field t_time[] = {
    {.key = "dt",
     .type = SP__T_DT,
     .store = SP__S_DBL,
     .off = OFF(time.dt),
     .aux = OFF(time.dt_auto),
     .b = {B_GT0},
     .dflt = {1},
     .doc = "\"auto\" (factor x the smallest stability limit: viscous, ion diffusion, shear; "
            "KAPSEL time_increment.auto) or a number > 0 [time]"},
    {.key = "factor",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = OFF(time.factor),
     .b = {{0, 2, SP__B_LO | SP__B_LO_OPEN | SP__B_HI}},
     .dflt = {1},
     .doc = "multiplier of the auto time step, in (0, 2]; unused with a numeric dt"},
    {0}};

static const sp__field t_output[] = {
    {.key = "every",
     .type = SP__T_INT,
     .store = SP__S_I64,
     .off = OFF(output.every),
     .b = {B_GE1},
     .dflt = {0},
     .flags = SP__F_RESOLVED,
     .dflt_doc = "max(1, steps/100)",
     .doc = "steps between snapshots (KAPSEL GTS)"},
    {.key = "fields",
     .type = SP__T_FLAGS,
     .store = SP__S_INT,
     .off = OFF(output.fields),
     .enums = ev_fields,
     .dflt = {SP_OUT_VELOCITY | SP_OUT_PHI},
     .doc = "grid fields in each snapshot; charge, potential and ions only in mode electrolyte"},
    {.key = "formats",
     .type = SP__T_FLAGS,
     .store = SP__S_INT,
     .off = OFF(output.formats),
     .enums = ev_formats,
     .dflt = {SP_FMT_HDF5},
     .doc = "hdf5: result.h5 with an XDMF sidecar; vtk: .vti/.vtp per snapshot plus .pvd series"},
    {.key = "checkpoint_every",
     .type = SP__T_INT,
     .store = SP__S_I64,
     .off = OFF(output.checkpoint_every),
     .b = {B_GE0},
     .dflt = {-1},
     .flags = SP__F_RESOLVED,
     .dflt_doc = "10 x every",
     .doc = "steps between restart checkpoints (0 = only at the end)"},
    {.key = "observables_every",
     .type = SP__T_INT,
     .store = SP__S_I64,
     .off = OFF(output.observables_every),
     .b = {B_GE1},
     .dflt = {1},
     .doc = "steps between rows of the observables time series"},
    {0}};

const sp__field sp__spec_root[] = {
    {.key = "schema",
     .type = SP__T_CONST,
     .enums = ev_schema,
     .doc = "schema id; other values are rejected"},
    {.key = "name",
     .type = SP__T_STRING,
     .off = OFF(name),
     .n = 128,
     .doc = "label shown in lists, at most 128 bytes (UTF-8)"},
    {.key = "mode",
     .type = SP__T_ENUM,
     .store = SP__S_INT,
     .off = OFF(mode),
     .enums = ev_mode,
     .flags = SP__F_REQUIRED,
     .doc = "KAPSEL constitutive_eq: Navier_Stokes, Shear_Navier_Stokes, Electrolyte"},
    {.key = "mesh",
     .type = SP__T_OBJECT,
     .sub = t_mesh,
     .flags = SP__F_REQUIRED,
     .doc = "grid, periodic in all directions (mode shear: walls in y)"},
    {.key = "fluid", .type = SP__T_OBJECT, .sub = t_fluid, .doc = "solvent"},
    {.key = "shear",
     .type = SP__T_OBJECT,
     .sub = t_shear,
     .cond_key = "mode",
     .cond_val = "shear",
     .flags = SP__F_COND_REQ | SP__F_COND_ONLY,
     .doc = "imposed shear flow; required with mode shear, not allowed otherwise"},
    {.key = "electrolyte",
     .type = SP__T_OBJECT,
     .sub = t_electrolyte,
     .cond_key = "mode",
     .cond_val = "electrolyte",
     .flags = SP__F_COND_REQ | SP__F_COND_ONLY,
     .doc = "ions, charges, field; required with mode electrolyte, not allowed otherwise"},
    {.key = "particles",
     .type = SP__T_OBJECT,
     .sub = t_particles,
     .aux = OFF(particles.nspecies),
     .flags = SP__F_PRESENCE,
     .doc = "colloids; absent = no particles"},
    {.key = "gravity", .type = SP__T_OBJECT, .sub = t_gravity, .doc = "body force on particles"},
    {.key = "time", .type = SP__T_OBJECT, .sub = t_time, .doc = "time step"},
    {.key = "steps",
     .type = SP__T_INT,
     .store = SP__S_I64,
     .off = OFF(steps),
     .b = {B_GE1},
     .flags = SP__F_REQUIRED,
     .doc = "the run ends at this step number (KAPSEL GTS x Num_snap)"},
    {.key = "output",
     .type = SP__T_OBJECT,
     .sub = t_output,
     .doc = "what is written and how often"},
    {.key = "seed",
     .type = SP__T_INT,
     .store = SP__S_U64,
     .off = OFF(seed),
     .b = {B_GE0},
     .dflt = {1},
     .doc = "seed of every random number the run draws"},
    {.key = "derived",
     .type = SP__T_IGNORE,
     .sub = sp__spec_derived,
     .doc = "written by the engine in the resolved spec (defaults filled in); ignored on input"},
    {0}};

#define DOFF(m) offsetof(sp_derived, m)
const sp__field sp__spec_derived[] = {
    {.key = "dt",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = DOFF(dt),
     .doc = "the time step used [time]"},
    {.key = "dt_viscous",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = DOFF(dt_viscous),
     .doc = "viscous limit 1/(nu K^2_max), K^2_max = sum_d (2 pi TRN_d / L_d)^2"},
    {.key = "box",
     .type = SP__T_VEC,
     .elem = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = DOFF(box),
     .n = 3,
     .doc = "box lengths L = n dx"},
    {.key = "volume_fraction",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = DOFF(volume_fraction),
     .doc = "sum of (4/3) pi a^3 over particles / V"},
    {.key = "reynolds",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = DOFF(reynolds),
     .doc = "2 a U rho / eta, U the largest particle velocity scale (Stokes velocity under "
            "gravity and species force, prescribed velocity, shear S a); 0 if none"},
    {.key = "bjerrum_length",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = DOFF(bjerrum_length),
     .doc = "e^2/(4 pi eps kT); 0 outside mode electrolyte"},
    {.key = "debye_length",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = DOFF(debye_length),
     .doc = "salt: the given one; salt-free: (4 pi l_B z^2 c)^-1/2; null if infinite; 0 outside "
            "mode electrolyte"},
    {.key = "kappa_a",
     .type = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = DOFF(kappa_a),
     .doc = "particles.radius / debye_length"},
    {.key = "zeta_dh",
     .type = SP__T_VEC,
     .elem = SP__T_NUMBER,
     .store = SP__S_DBL,
     .off = DOFF(zeta_dh),
     .n = SP_MAX_SPECIES,
     .doc = "Debye-Hueckel zeta potential of each species index, (kT/e) Z l_B / (a (1 + kappa a)) "
            "(seed paper eq. 41) [kT/e]; 0 beyond the species count and outside mode electrolyte"},
    {0}};

/* ======================================================================
 * Table helpers
 * ====================================================================== */

int sp__field_find(const sp__field *tab, const char *key) {
  for (int i = 0; tab[i].type != SP__T_END; i++)
    if (strcmp(tab[i].key, key) == 0) return i;
  return -1;
}

const char *sp__enum_name(const sp__enumval *e, int v) {
  for (; e && e->name; e++)
    if (e->value == v) return e->name;
  return NULL;
}

static const sp__enumval *enum_find(const sp__enumval *e, const char *name) {
  for (; e && e->name; e++)
    if (strcmp(e->name, name) == 0) return e;
  return NULL;
}

double sp__field_get(const void *addr, int store) {
  switch (store) {
  case SP__S_INT: return (double)*(const int *)addr;
  case SP__S_I64: return (double)*(const int64_t *)addr;
  case SP__S_U64: return (double)*(const uint64_t *)addr;
  case SP__S_DBL: return *(const double *)addr;
  default: return 0;
  }
}

void sp__field_set(void *addr, int store, double v) {
  switch (store) {
  case SP__S_INT: *(int *)addr = (int)v; break;
  case SP__S_I64: *(int64_t *)addr = (int64_t)v; break;
  case SP__S_U64: *(uint64_t *)addr = (uint64_t)v; break;
  case SP__S_DBL: *(double *)addr = v; break;
  default: break;
  }
}

static size_t store_size(int store) {
  switch (store) {
  case SP__S_INT: return sizeof(int);
  case SP__S_I64: return sizeof(int64_t);
  case SP__S_U64: return sizeof(uint64_t);
  case SP__S_DBL: return sizeof(double);
  default: return 0;
  }
}

static int get_int(const char *base, size_t off) { return *(const int *)(base + off); }

int64_t sp__array_count(const sp__field *f, const char *base) {
  if (f->flags & SP__F_HEAP) return *(const int64_t *)(base + f->aux);
  return get_int(base, f->aux);
}

char *sp__array_elem(const sp__field *f, char *base, int64_t i) {
  char *first = (f->flags & SP__F_HEAP) ? *(char **)(base + f->off) : base + f->off;
  return first ? first + (size_t)i * f->stride : NULL;
}

int sp__field_cond(const sp__field *tab, const sp__field *f, const char *base) {
  if (!f->cond_key) return 1;
  int si = sp__field_find(tab, f->cond_key);
  if (si < 0) return 1;
  const sp__field *s = &tab[si];
  if (s->type == SP__T_OBJECT) /* condition "sibling is null" */
    return get_int(base, s->aux) == 0;
  const sp__enumval *e = enum_find(s->enums, f->cond_val);
  return e && get_int(base, s->off) == e->value;
}

void sp__fmt_double(double v, char *buf, size_t n) {
  if (!isfinite(v)) {
    snprintf(buf, n, "%s", isnan(v) ? "NaN" : v > 0 ? "Infinity" : "-Infinity");
    return;
  }
  for (int prec = 15; prec <= 17; prec++) {
    snprintf(buf, n, "%.*g", prec, v);
    if (strtod(buf, NULL) == v) return;
  }
}

void sp__field_rule(int kind, const sp__bound *b, char *buf, size_t n) {
  const char *what =
      kind == SP__T_INT ? ((b->flags & SP__B_EVEN) ? "an even integer" : "an integer") : "a number";
  char lo[32], hi[32];
  sp__fmt_double(b->lo, lo, sizeof lo);
  sp__fmt_double(b->hi, hi, sizeof hi);
  int haslo = (b->flags & SP__B_LO) != 0, hashi = (b->flags & SP__B_HI) != 0;
  if (haslo && hashi)
    snprintf(buf, n, "%s in %c%s, %s%c", what, (b->flags & SP__B_LO_OPEN) ? '(' : '[', lo, hi,
             (b->flags & SP__B_HI_OPEN) ? ')' : ']');
  else if (haslo)
    snprintf(buf, n, "%s %s %s", what, (b->flags & SP__B_LO_OPEN) ? ">" : ">=", lo);
  else if (hashi)
    snprintf(buf, n, "%s %s %s", what, (b->flags & SP__B_HI_OPEN) ? "<" : "<=", hi);
  else
    snprintf(buf, n, "%s", what);
}

static int in_bounds(const sp__bound *b, double v) {
  if (b->flags & SP__B_LO) {
    if ((b->flags & SP__B_LO_OPEN) ? !(v > b->lo) : !(v >= b->lo)) return 0;
  }
  if (b->flags & SP__B_HI) {
    if ((b->flags & SP__B_HI_OPEN) ? !(v < b->hi) : !(v <= b->hi)) return 0;
  }
  return 1;
}

static const sp__bound *elem_bound(const sp__field *f, int i) {
  return (f->flags & SP__F_PER_ELEM) ? &f->b[i] : &f->b[0];
}

/* ======================================================================
 * Defaults
 * ====================================================================== */

void sp__fill_defaults(const sp__field *tab, char *base) {
  for (const sp__field *f = tab; f->type != SP__T_END; f++) {
    char *a = base + f->off;
    switch (f->type) {
    case SP__T_OBJECT:
      if (f->flags & SP__F_PRESENCE) *(int *)(base + f->aux) = 0;
      sp__fill_defaults(f->sub, base);
      if (f->flags & SP__F_PRESENCE) *(int *)(base + f->aux) = 0;
      break;
    case SP__T_ARRAY:
      if (f->flags & SP__F_HEAP) {
        *(void **)a = NULL;
        *(int64_t *)(base + f->aux) = 0;
      } else {
        for (int i = 0; i < f->nmax; i++)
          sp__fill_defaults(f->sub, a + (size_t)i * f->stride);
        *(int *)(base + f->aux) = 0;
      }
      break;
    case SP__T_INT:
    case SP__T_NUMBER:
    case SP__T_BOOL:
    case SP__T_ENUM:
    case SP__T_FLAGS: sp__field_set(a, f->store, f->dflt[0]); break;
    case SP__T_VEC:
      for (int i = 0; i < f->n; i++)
        sp__field_set(a + i * store_size(f->store), f->store, f->dflt[i]);
      break;
    case SP__T_STRING: a[0] = '\0'; break;
    case SP__T_DT:
      *(int *)(base + f->aux) = 1;
      *(double *)a = 0;
      break;
    default: break;
    }
  }
}

sp_params sp_params_default(void) {
  sp_params p;
  memset(&p, 0, sizeof p);
  sp__fill_defaults(sp__spec_root, (char *)&p);
  return p;
}

void sp_params_free(sp_params *p) {
  if (!p) return;
  sp__free(p->particles.init.user);
  p->particles.init.user = NULL;
  p->particles.init.nuser = 0;
}

int sp_params_copy(sp_params *dst, const sp_params *src) {
  sp_user_particle *u = NULL;
  int64_t n = src->particles.init.nuser;
  if (src->particles.init.user && n > 0) {
    u = sp__malloc((size_t)n * sizeof *u);
    if (!u) {
      *dst = *src;
      dst->particles.init.user = NULL;
      dst->particles.init.nuser = 0;
      return SP_ENOMEM;
    }
    memcpy(u, src->particles.init.user, (size_t)n * sizeof *u);
  }
  *dst = *src;
  dst->particles.init.user = u;
  if (!u) dst->particles.init.nuser = 0;
  return SP_OK;
}

int64_t sp_params_nparticles(const sp_params *p) {
  int64_t n = 0;
  int ns = p->particles.nspecies;
  if (ns > SP_MAX_SPECIES) ns = SP_MAX_SPECIES;
  for (int s = 0; s < ns; s++)
    if (p->particles.species[s].count > 0) n += p->particles.species[s].count;
  return n;
}

double sp_params_species_radius(const sp_params *p, int s) {
  if (s < 0 || s >= SP_MAX_SPECIES) return p->particles.radius;
  double r = p->particles.species[s].radius;
  return r > 0 ? r : p->particles.radius;
}

void sp__params_resolve(sp_params *p) {
  if (p->output.every == 0) p->output.every = p->steps / 100 > 1 ? p->steps / 100 : 1;
  if (p->output.checkpoint_every == -1) {
    double c = 10.0 * (double)p->output.every;
    p->output.checkpoint_every =
        c > SP__INT_MAX_EXACT ? (int64_t)SP__INT_MAX_EXACT : 10 * p->output.every;
  }
  int ns = p->particles.nspecies;
  if (ns > SP_MAX_SPECIES) ns = SP_MAX_SPECIES;
  for (int s = 0; s < ns; s++)
    if (p->particles.species[s].radius == 0) p->particles.species[s].radius = p->particles.radius;
  if (p->mode == SP_MODE_SHEAR) p->fluid.fix_cell[1] = 1;
}

/* ======================================================================
 * Error context: the JSON Pointer being visited and the error count
 * ====================================================================== */

typedef struct sp__pctx {
  sp_spec_errors *errs;
  int nerr;
  int oom;
  size_t plen;
  char ptr[320];
} sp__pctx;

static void push_key(sp__pctx *c, const char *key) {
  size_t n = c->plen;
  if (n + 1 < sizeof c->ptr) c->ptr[n++] = '/';
  for (const char *s = key; *s && n + 3 < sizeof c->ptr; s++) {
    if (*s == '~' || *s == '/') {
      c->ptr[n++] = '~';
      c->ptr[n++] = *s == '~' ? '0' : '1';
    } else {
      c->ptr[n++] = *s;
    }
  }
  c->ptr[n] = '\0';
  c->plen = n;
}

static void push_index(sp__pctx *c, int64_t i) {
  int w = snprintf(c->ptr + c->plen, sizeof c->ptr - c->plen, "/%lld", (long long)i);
  if (w > 0 && c->plen + (size_t)w < sizeof c->ptr) c->plen += (size_t)w;
  c->ptr[c->plen] = '\0';
}

static void pop_to(sp__pctx *c, size_t len) {
  c->plen = len;
  c->ptr[len] = '\0';
}

__attribute__((format(printf, 3, 4))) static void perr(sp__pctx *c, const char *rule,
                                                       const char *fmt, ...) {
  char msg[384];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  c->nerr++;
  if (sp__spec_error_add(c->errs, c->ptr, rule, "%s", msg) != SP_OK) c->oom = 1;
}

/* Copy at most max bytes of src for a message: control characters, quotes
 * and backslashes become '?', a cut never splits a UTF-8 sequence, and a
 * cut text ends in "...". */
static void safe_text(char *dst, size_t n, const char *src, size_t max) {
  size_t len = strlen(src), k = 0;
  if (max + 4 > n) max = n > 4 ? n - 4 : 0;
  size_t take = len < max ? len : max;
  while (take < len && take > 0 && ((unsigned char)src[take] & 0xC0) == 0x80)
    take--;
  for (size_t i = 0; i < take; i++) {
    unsigned char ch = (unsigned char)src[i];
    dst[k++] = (ch < 0x20 || ch == '"' || ch == '\\' || ch == 0x7f) ? '?' : (char)ch;
  }
  if (take < len) {
    memcpy(dst + k, "...", 3);
    k += 3;
  }
  dst[k] = '\0';
}

/* Short text of a received JSON value for messages. */
static void describe(const cJSON *v, char *buf, size_t n) {
  if (cJSON_IsNumber(v)) {
    if (isinf(v->valuedouble))
      snprintf(buf, n, "a number that overflows to %sinfinity", v->valuedouble < 0 ? "-" : "");
    else
      sp__fmt_double(v->valuedouble, buf, n);
  } else if (cJSON_IsString(v)) {
    char t[64];
    safe_text(t, sizeof t, v->valuestring, 48);
    snprintf(buf, n, "\"%s\"", t);
  } else if (cJSON_IsBool(v)) {
    snprintf(buf, n, "%s", cJSON_IsTrue(v) ? "true" : "false");
  } else if (cJSON_IsNull(v)) {
    snprintf(buf, n, "null");
  } else if (cJSON_IsArray(v)) {
    snprintf(buf, n, "an array of %d", cJSON_GetArraySize(v));
  } else if (cJSON_IsObject(v)) {
    snprintf(buf, n, "an object");
  } else {
    snprintf(buf, n, "an invalid value");
  }
}

static void fmt_value(double v, int kind, char *buf, size_t n) {
  if (kind == SP__T_INT && fabs(v) < 1e18 && v == floor(v))
    snprintf(buf, n, "%lld", (long long)v);
  else
    sp__fmt_double(v, buf, n);
}

/* Range, parity and integrality of a number already known to be a number
 * (kind SP__T_INT or SP__T_NUMBER).  got: text of the received value. */
static int check_number(sp__pctx *c, int kind, const sp__bound *b, double v, const char *got) {
  char rule[96];
  sp__field_rule(kind, b, rule, sizeof rule);
  if (!isfinite(v)) {
    perr(c, "finite", "must be %s; non-finite values are not allowed (got %s)", rule, got);
    return 1;
  }
  if (kind == SP__T_INT) {
    if (v != floor(v)) {
      perr(c, "integer", "must be %s (got %s)", rule, got);
      return 1;
    }
    if (fabs(v) > SP__INT_MAX_EXACT) {
      perr(c, "integer", "must be %s of magnitude at most 2^53 (got %s)", rule, got);
      return 1;
    }
    if ((b->flags & SP__B_EVEN) && fmod(v, 2.0) != 0) {
      perr(c, "even", "must be %s (got %s)", rule, got);
      return 1;
    }
  }
  if (!in_bounds(b, v)) {
    perr(c, "range", "must be %s (got %s)", rule, got);
    return 1;
  }
  return 0;
}

static void enum_list(const sp__enumval *e, char *buf, size_t n) {
  size_t k = 0;
  buf[0] = '\0';
  for (; e && e->name && k < n; e++) {
    int w = snprintf(buf + k, n - k, "%s\"%s\"", k ? ", " : "", e->name);
    if (w < 0) break;
    k += (size_t)w;
  }
}

/* ======================================================================
 * The parser
 * ====================================================================== */

static int parse_object(sp__pctx *c, const sp__field *tab, const cJSON *obj, char *base);

/* One scalar (INT, NUMBER, BOOL) into addr. */
static int parse_scalar(sp__pctx *c, const sp__field *f, int kind, const sp__bound *b,
                        const cJSON *it, void *addr) {
  char got[96];
  describe(it, got, sizeof got);
  if (kind == SP__T_BOOL) {
    if (!cJSON_IsBool(it)) {
      perr(c, "type", "must be a boolean (got %s)", got);
      return 1;
    }
    sp__field_set(addr, f->store, cJSON_IsTrue(it) ? 1 : 0);
    return 0;
  }
  if (!cJSON_IsNumber(it)) {
    char rule[96];
    sp__field_rule(kind, b, rule, sizeof rule);
    perr(c, "type", "must be %s (got %s)", rule, got);
    return 1;
  }
  if (check_number(c, kind, b, it->valuedouble, got)) return 1;
  sp__field_set(addr, f->store, it->valuedouble);
  return 0;
}

static int parse_value(sp__pctx *c, const sp__field *f, const cJSON *it, char *base) {
  char got[96];
  describe(it, got, sizeof got);
  char *a = base + f->off;
  switch (f->type) {
  case SP__T_INT:
  case SP__T_NUMBER:
  case SP__T_BOOL: return parse_scalar(c, f, f->type, &f->b[0], it, a);

  case SP__T_ENUM:
  case SP__T_CONST: {
    const sp__enumval *e = cJSON_IsString(it) ? enum_find(f->enums, it->valuestring) : NULL;
    if (!e) {
      char list[256];
      enum_list(f->enums, list, sizeof list);
      if (f->type == SP__T_CONST)
        perr(c, cJSON_IsString(it) ? "schema" : "type", "must be %s (got %s)", list, got);
      else
        perr(c, cJSON_IsString(it) ? "enum" : "type", "must be one of %s (got %s)", list, got);
      return 1;
    }
    if (f->type == SP__T_ENUM) sp__field_set(a, f->store, e->value);
    return 0;
  }

  case SP__T_STRING: {
    if (!cJSON_IsString(it)) {
      perr(c, "type", "must be a string of at most %d bytes (got %s)", f->n, got);
      return 1;
    }
    size_t len = strlen(it->valuestring);
    if (len > (size_t)f->n) {
      perr(c, "length", "must be a string of at most %d bytes (got %zu bytes)", f->n, len);
      return 1;
    }
    memcpy(a, it->valuestring, len + 1);
    return 0;
  }

  case SP__T_VEC: {
    const char *ename = f->elem == SP__T_INT    ? "integers"
                        : f->elem == SP__T_BOOL ? "booleans"
                                                : "numbers";
    if (!cJSON_IsArray(it) || cJSON_GetArraySize(it) != f->n) {
      perr(c, cJSON_IsArray(it) ? "items" : "type", "must be an array of %d %s (got %s)", f->n,
           ename, got);
      return 1;
    }
    int bad = 0, i = 0;
    size_t len = c->plen;
    for (const cJSON *e = it->child; e; e = e->next, i++) {
      push_index(c, i);
      bad |= parse_scalar(c, f, f->elem, elem_bound(f, i), e, a + (size_t)i * store_size(f->store));
      pop_to(c, len);
    }
    return bad;
  }

  case SP__T_FLAGS: {
    if (!cJSON_IsArray(it)) {
      char list[256];
      enum_list(f->enums, list, sizeof list);
      perr(c, "type", "must be an array of distinct strings from %s (got %s)", list, got);
      return 1;
    }
    int mask = 0, bad = 0, i = 0;
    size_t len = c->plen;
    for (const cJSON *e = it->child; e; e = e->next, i++) {
      push_index(c, i);
      const sp__enumval *ev = cJSON_IsString(e) ? enum_find(f->enums, e->valuestring) : NULL;
      char g[96];
      describe(e, g, sizeof g);
      if (!ev) {
        char list[256];
        enum_list(f->enums, list, sizeof list);
        perr(c, cJSON_IsString(e) ? "enum" : "type", "must be one of %s (got %s)", list, g);
        bad = 1;
      } else if (mask & ev->value) {
        perr(c, "unique", "must not repeat an entry (got %s twice)", g);
        bad = 1;
      } else {
        mask |= ev->value;
      }
      pop_to(c, len);
    }
    if (!bad) sp__field_set(a, f->store, mask);
    return bad;
  }

  case SP__T_DT: {
    if (cJSON_IsString(it) && strcmp(it->valuestring, "auto") == 0) {
      *(int *)(base + f->aux) = 1;
      *(double *)a = 0;
      return 0;
    }
    if (!cJSON_IsNumber(it)) {
      perr(c, "type", "must be \"auto\" or a number > 0 (got %s)", got);
      return 1;
    }
    if (check_number(c, SP__T_NUMBER, &f->b[0], it->valuedouble, got)) return 1;
    *(int *)(base + f->aux) = 0;
    *(double *)a = it->valuedouble;
    return 0;
  }

  case SP__T_OBJECT:
    if ((f->flags & SP__F_NULLABLE) && cJSON_IsNull(it)) {
      if (f->flags & SP__F_PRESENCE) *(int *)(base + f->aux) = 0;
      return 0;
    }
    if (!cJSON_IsObject(it)) {
      perr(c, "type", "must be an object%s (got %s)", (f->flags & SP__F_NULLABLE) ? " or null" : "",
           got);
      return 1;
    }
    if (f->flags & SP__F_PRESENCE) *(int *)(base + f->aux) = 1;
    return parse_object(c, f->sub, it, base);

  case SP__T_IGNORE:
    if (!cJSON_IsObject(it)) {
      perr(c, "type", "must be an object (got %s)", got);
      return 1;
    }
    return 0;

  case SP__T_ARRAY: {
    int n = cJSON_IsArray(it) ? cJSON_GetArraySize(it) : -1;
    if (n < 0) {
      perr(c, "type", "must be an array of objects (got %s)", got);
      return 1;
    }
    if (n < f->n || n > f->nmax) {
      perr(c, "items", "must have %d to %d entries (got %d)", f->n, f->nmax, n);
      return 1;
    }
    if (f->flags & SP__F_HEAP) {
      char **slot = (char **)a;
      sp__free(*slot);
      *slot = NULL;
      *(int64_t *)(base + f->aux) = 0;
      if (n > 0) {
        *slot = sp__calloc((size_t)n, f->stride);
        if (!*slot) {
          c->oom = 1;
          return 1;
        }
        for (int i = 0; i < n; i++)
          sp__fill_defaults(f->sub, *slot + (size_t)i * f->stride);
      }
      *(int64_t *)(base + f->aux) = n;
    } else {
      *(int *)(base + f->aux) = n;
    }
    int bad = 0, i = 0;
    size_t len = c->plen;
    for (const cJSON *e = it->child; e; e = e->next, i++) {
      push_index(c, i);
      char *eb = sp__array_elem(f, base, i);
      if (!cJSON_IsObject(e)) {
        char g[96];
        describe(e, g, sizeof g);
        perr(c, "type", "must be an object (got %s)", g);
        bad = 1;
      } else {
        bad |= parse_object(c, f->sub, e, eb);
      }
      pop_to(c, len);
    }
    return bad;
  }
  default: return 1;
  }
}

/* Text of a condition for messages: `mode "shear"`, `salt null`. */
static void cond_text(const sp__field *f, char *buf, size_t n) {
  if (f->cond_val)
    snprintf(buf, n, "%s \"%s\"", f->cond_key, f->cond_val);
  else
    snprintf(buf, n, "%s null", f->cond_key);
}

/* Current value of the condition's sibling, for messages. */
static void cond_actual(const sp__field *tab, const sp__field *f, const char *base, char *buf,
                        size_t n) {
  int si = sp__field_find(tab, f->cond_key);
  const sp__field *s = &tab[si];
  if (s->type == SP__T_OBJECT)
    snprintf(buf, n, "%s is an object", s->key);
  else
    snprintf(buf, n, "%s is \"%s\"", s->key,
             sp__enum_name(s->enums, get_int(base, s->off))
                 ? sp__enum_name(s->enums, get_int(base, s->off))
                 : "?");
}

/* Walk obj's members: unknown and duplicate keys, each known value (those
 * with a condition after their sibling), then missing required keys. */
static int parse_object(sp__pctx *c, const sp__field *tab, const cJSON *obj, char *base) {
  enum { MAXF = 32 };
  const cJSON *items[MAXF] = {0};
  unsigned char bad[MAXF] = {0};
  int nf = 0, anybad = 0;
  while (tab[nf].type != SP__T_END)
    nf++;
  size_t len = c->plen;

  for (const cJSON *m = obj->child; m; m = m->next) {
    const char *key = m->string ? m->string : "";
    push_key(c, key);
    int i = sp__field_find(tab, key);
    if (i < 0) {
      char allowed[256];
      size_t k = 0;
      allowed[0] = '\0';
      for (int j = 0; j < nf && k < sizeof allowed; j++) {
        int w = snprintf(allowed + k, sizeof allowed - k, "%s%s", j ? ", " : "", tab[j].key);
        if (w < 0) break;
        k += (size_t)w;
      }
      char k64[80];
      safe_text(k64, sizeof k64, key, 64);
      perr(c, "unknown", "unknown key \"%s\" (allowed: %s)", k64, allowed);
      anybad = 1;
    } else if (items[i]) {
      perr(c, "duplicate", "duplicate key \"%s\" (each key may appear once)", key);
      anybad = 1;
    } else {
      items[i] = m;
      if (!tab[i].cond_key && parse_value(c, &tab[i], m, base)) bad[i] = anybad = 1;
    }
    pop_to(c, len);
    if (c->oom) return 1;
  }

  for (int i = 0; i < nf; i++) {
    const sp__field *f = &tab[i];
    if (!f->cond_key) continue;
    int si = sp__field_find(tab, f->cond_key);
    /* The condition is known unless its sibling failed or is missing. */
    int known = si >= 0 && !bad[si] && (items[si] || !(tab[si].flags & SP__F_REQUIRED));
    int holds = known ? sp__field_cond(tab, f, base) : -1;
    push_key(c, f->key);
    char want[96], actual[96];
    cond_text(f, want, sizeof want);
    if (items[i]) {
      if (holds == 0 && (f->flags & SP__F_COND_ONLY)) {
        cond_actual(tab, f, base, actual, sizeof actual);
        perr(c, "condition", "only allowed with %s (%s)", want, actual);
        bad[i] = anybad = 1;
      } else if (parse_value(c, f, items[i], base)) {
        bad[i] = anybad = 1;
      }
    } else if (holds == 1 && (f->flags & SP__F_COND_REQ)) {
      perr(c, "required", "missing: required with %s", want);
      anybad = 1;
    }
    pop_to(c, len);
    if (c->oom) return 1;
  }

  for (int i = 0; i < nf; i++) {
    if (!(tab[i].flags & SP__F_REQUIRED) || items[i]) continue;
    push_key(c, tab[i].key);
    perr(c, "required", "missing: required key \"%s\"", tab[i].key);
    pop_to(c, len);
    anybad = 1;
  }
  return anybad;
}

/* Byte offset -> 1-based line and column. */
static void line_col(const char *s, size_t off, int *line, int *col) {
  int l = 1, cl = 1;
  for (size_t i = 0; i < off; i++) {
    if (s[i] == '\n') {
      l++;
      cl = 1;
    } else {
      cl++;
    }
  }
  *line = l;
  *col = cl;
}

static void parse_error(sp__pctx *c, const char *json, size_t len, size_t off, const char *what) {
  int line, col;
  if (off > len) off = len;
  line_col(json, off, &line, &col);
  char near[40];
  size_t k = 0;
  for (size_t i = off; i < len && k < 24; i++) {
    const unsigned char ch = (unsigned char)json[i];
    near[k++] = (ch < 0x20 || ch >= 0x7f || ch == '"' || ch == '\\') ? ' ' : (char)ch;
  }
  near[k] = '\0';
  const char *hint = "";
  const char *at = json + off;
  size_t rest = len - off;
  if ((rest >= 3 && !strncmp(at, "NaN", 3)) || (rest >= 8 && !strncmp(at, "Infinity", 8)) ||
      (rest >= 9 && !strncmp(at, "-Infinity", 9)) || (rest >= 3 && !strncmp(at, "inf", 3)))
    hint = "; NaN and Infinity are not numbers in JSON, and non-finite values are not allowed";
  perr(c, "parse", "%s at byte %zu (line %d, column %d)%s%s%s%s", what, off, line, col,
       k ? ", near \"" : "", near, k ? "\"" : "", hint);
}

/* Length of the valid UTF-8 sequence at s (max n bytes), 0 if invalid
 * (overlong forms, surrogates and code points above U+10FFFF included). */
static size_t utf8_len(const unsigned char *s, size_t n) {
  unsigned c = s[0];
  if (c < 0x80) return 1;
  size_t k = c >= 0xF0 ? 4 : c >= 0xE0 ? 3 : c >= 0xC2 ? 2 : 0;
  if (k == 0 || c > 0xF4 || k > n) return 0;
  for (size_t i = 1; i < k; i++)
    if ((s[i] & 0xC0) != 0x80) return 0;
  if (c == 0xE0 && s[1] < 0xA0) return 0;  /* overlong */
  if (c == 0xED && s[1] >= 0xA0) return 0; /* surrogate */
  if (c == 0xF0 && s[1] < 0x90) return 0;  /* overlong */
  if (c == 0xF4 && s[1] >= 0x90) return 0; /* > U+10FFFF */
  return k;
}

static int is_digit(char c) { return c >= '0' && c <= '9'; }

/* What cJSON lets through but RFC 8259 does not: numbers such as 01, 1.
 * or 1.e5, raw control characters inside strings, whitespace other than
 * space, tab, CR and LF, and invalid UTF-8.  Run on a text cJSON accepted.
 * Returns 0, or 1 with *off and *what describing the first problem. */
static int strict_scan(const char *s, size_t len, size_t *off, const char **what) {
  size_t i = 0;
  while (i < len) {
    const unsigned char c = (unsigned char)s[i];
    if (c >= 0x80) {
      size_t k = utf8_len((const unsigned char *)s + i, len - i);
      if (!k) {
        *off = i, *what = "invalid UTF-8";
        return 1;
      }
      i += k;
    } else if (c == '"') {
      for (i++; i < len && s[i] != '"'; i++) {
        if ((unsigned char)s[i] < 0x20) {
          *off = i, *what = "invalid JSON: control character in a string (escape it)";
          return 1;
        }
        if ((unsigned char)s[i] >= 0x80) {
          size_t k = utf8_len((const unsigned char *)s + i, len - i);
          if (!k) {
            *off = i, *what = "invalid UTF-8";
            return 1;
          }
          i += k - 1;
        } else if (s[i] == '\\') {
          i++;
        }
      }
      i++;
    } else if (c == '-' || is_digit((char)c)) {
      const size_t start = i;
      if (s[i] == '-') i++;
      if (i < len && s[i] == '0') {
        i++;
      } else if (i < len && is_digit(s[i])) {
        while (i < len && is_digit(s[i]))
          i++;
      } else {
        *off = start, *what = "invalid JSON number: a digit must follow '-'";
        return 1;
      }
      if (i < len && is_digit(s[i])) {
        *off = start, *what = "invalid JSON number: leading zero";
        return 1;
      }
      if (i < len && s[i] == '.') {
        i++;
        if (!(i < len && is_digit(s[i]))) {
          *off = start, *what = "invalid JSON number: a digit must follow '.'";
          return 1;
        }
        while (i < len && is_digit(s[i]))
          i++;
      }
      if (i < len && (s[i] == 'e' || s[i] == 'E')) {
        i++;
        if (i < len && (s[i] == '+' || s[i] == '-')) i++;
        if (!(i < len && is_digit(s[i]))) {
          *off = start, *what = "invalid JSON number: a digit must follow the exponent";
          return 1;
        }
        while (i < len && is_digit(s[i]))
          i++;
      }
    } else if (c <= 0x20 && c != ' ' && c != '\t' && c != '\n' && c != '\r') {
      *off = i, *what = "invalid JSON: control character outside a string";
      return 1;
    } else {
      i++;
    }
  }
  return 0;
}

int sp_spec_parse(const char *json, size_t len, sp_params *out, sp_spec_errors *errs) {
  sp__pctx c;
  memset(&c, 0, sizeof c);
  c.errs = errs;
  const int start = errs ? errs->count : 0;
  sp_params p = sp_params_default();
  int rc = SP_EINVAL;

  if (!json || len == 0) {
    perr(&c, "parse", "invalid JSON at byte 0: the document is empty");
    goto done;
  }
  const char *end = NULL;
  cJSON *root = cJSON_ParseWithLengthOpts(json, len, &end, 0);
  if (!root) {
    size_t off = end ? (size_t)(end - json) : 0;
    parse_error(&c, json, len, off, "invalid JSON");
    goto done;
  }
  size_t off = end ? (size_t)(end - json) : len;
  while (off < len &&
         (json[off] == ' ' || json[off] == '\t' || json[off] == '\n' || json[off] == '\r'))
    off++;
  if (off < len) {
    cJSON_Delete(root);
    parse_error(&c, json, len, off, "invalid JSON: text after the document");
    goto done;
  }
  size_t bad_off = 0;
  const char *bad_what = NULL;
  if (strict_scan(json, off, &bad_off, &bad_what)) {
    cJSON_Delete(root);
    parse_error(&c, json, len, bad_off, bad_what);
    goto done;
  }
  if (!cJSON_IsObject(root)) {
    char got[96];
    describe(root, got, sizeof got);
    perr(&c, "type", "the document must be a JSON object (got %s)", got);
    cJSON_Delete(root);
    goto done;
  }
  parse_object(&c, sp__spec_root, root, (char *)&p);
  cJSON_Delete(root);
  if (c.oom) goto done;

  sp__params_resolve(&p);
  unsigned skip = errs ? sp__sections_of(errs, start) : (c.nerr ? SP__SEC_ALL : 0u);
  if (sp__params_cross_check(&p, skip, errs, &c.nerr) != SP_OK) c.oom = 1;

done:
  if (c.oom)
    rc = SP_ENOMEM;
  else if (c.nerr == 0)
    rc = SP_OK;
  if (rc == SP_OK && out) {
    *out = p;
  } else {
    sp_params_free(&p);
    if (out) *out = sp_params_default();
  }
  return rc;
}

/* ======================================================================
 * Per-field checks of a typed struct (sp_params_validate)
 * ====================================================================== */

static void check_struct(sp__pctx *c, const sp__field *tab, char *base) {
  size_t len = c->plen;
  for (const sp__field *f = tab; f->type != SP__T_END; f++) {
    if (f->cond_key && !sp__field_cond(tab, f, base)) continue;
    char *a = base + f->off;
    char got[64];
    push_key(c, f->key);
    switch (f->type) {
    case SP__T_INT:
    case SP__T_NUMBER: {
      double v = sp__field_get(a, f->store);
      fmt_value(v, f->type, got, sizeof got);
      check_number(c, f->type, &f->b[0], v, got);
      break;
    }
    case SP__T_ENUM: {
      int v = get_int(base, f->off);
      if (!sp__enum_name(f->enums, v)) {
        char list[256];
        enum_list(f->enums, list, sizeof list);
        perr(c, "enum", "must be one of %s (got the value %d)", list, v);
      }
      break;
    }
    case SP__T_FLAGS: {
      int allowed = 0, v = get_int(base, f->off);
      for (const sp__enumval *e = f->enums; e->name; e++)
        allowed |= e->value;
      if (v & ~allowed) perr(c, "enum", "has unknown bits 0x%x", (unsigned)(v & ~allowed));
      break;
    }
    case SP__T_STRING:
      if (!memchr(a, '\0', (size_t)f->n + 1))
        perr(c, "length", "must be a string of at most %d bytes (not terminated)", f->n);
      break;
    case SP__T_VEC:
      if (f->elem == SP__T_BOOL) break;
      for (int i = 0; i < f->n; i++) {
        size_t l2 = c->plen;
        push_index(c, i);
        double v = sp__field_get(a + (size_t)i * store_size(f->store), f->store);
        fmt_value(v, f->elem, got, sizeof got);
        check_number(c, f->elem, elem_bound(f, i), v, got);
        pop_to(c, l2);
      }
      break;
    case SP__T_DT:
      if (!get_int(base, f->aux)) {
        double v = *(double *)a;
        sp__fmt_double(v, got, sizeof got);
        if (!isfinite(v) || !(v > 0))
          perr(c, "range", "must be \"auto\" or a number > 0 (got %s)", got);
      }
      break;
    case SP__T_OBJECT:
      if ((f->flags & SP__F_PRESENCE) && get_int(base, f->aux) == 0) break;
      check_struct(c, f->sub, base);
      break;
    case SP__T_ARRAY: {
      int64_t n = sp__array_count(f, base);
      if (n < f->n || n > f->nmax) {
        perr(c, "items", "must have %d to %d entries (got %lld)", f->n, f->nmax, (long long)n);
        break;
      }
      if (n > 0 && !sp__array_elem(f, base, 0)) {
        perr(c, "items", "has %lld entries but no array", (long long)n);
        break;
      }
      size_t l2 = c->plen;
      for (int64_t i = 0; i < n; i++) {
        push_index(c, i);
        check_struct(c, f->sub, sp__array_elem(f, base, i));
        pop_to(c, l2);
      }
      break;
    }
    default: break;
    }
    pop_to(c, len);
  }
}

int sp_params_validate(const sp_params *p, sp_spec_errors *errs) {
  sp__pctx c;
  memset(&c, 0, sizeof c);
  c.errs = errs;
  const int start = errs ? errs->count : 0;
  sp_params q = *p; /* shallow: the user array is only read */
  sp__params_resolve(&q);
  check_struct(&c, sp__spec_root, (char *)&q);
  if (!c.oom) {
    unsigned skip = errs ? sp__sections_of(errs, start) : (c.nerr ? SP__SEC_ALL : 0u);
    if (sp__params_cross_check(&q, skip, errs, &c.nerr) != SP_OK) c.oom = 1;
  }
  return c.oom ? SP_ENOMEM : c.nerr ? SP_EINVAL : SP_OK;
}

/* ======================================================================
 * Equality over the table (tests, resume checks)
 * ====================================================================== */

static int equal_walk(const sp__field *tab, const char *a, const char *b, sp__pctx *c) {
  size_t len = c->plen;
  for (const sp__field *f = tab; f->type != SP__T_END; f++) {
    int ca = sp__field_cond(tab, f, a), cb = sp__field_cond(tab, f, b);
    push_key(c, f->key);
    int eq = 1;
    if (ca != cb) {
      eq = 0;
    } else if (!ca) {
      eq = 1;
    } else {
      const char *pa = a + f->off, *pb = b + f->off;
      switch (f->type) {
      case SP__T_INT:
      case SP__T_NUMBER:
      case SP__T_BOOL:
      case SP__T_ENUM:
      case SP__T_FLAGS: eq = memcmp(pa, pb, store_size(f->store)) == 0; break;
      case SP__T_VEC: eq = memcmp(pa, pb, (size_t)f->n * store_size(f->store)) == 0; break;
      case SP__T_STRING: eq = strcmp(pa, pb) == 0; break;
      case SP__T_DT:
        eq = get_int(a, f->aux) == get_int(b, f->aux) &&
             (get_int(a, f->aux) || memcmp(pa, pb, sizeof(double)) == 0);
        break;
      case SP__T_OBJECT:
        if (f->flags & SP__F_PRESENCE) {
          int xa = get_int(a, f->aux) != 0, xb = get_int(b, f->aux) != 0;
          if (xa != xb) {
            eq = 0;
            break;
          }
          if (!xa) break;
        }
        if (!equal_walk(f->sub, a, b, c)) return 0;
        break;
      case SP__T_ARRAY: {
        int64_t na = sp__array_count(f, a), nb = sp__array_count(f, b);
        if (na != nb) {
          eq = 0;
          break;
        }
        for (int64_t i = 0; i < na; i++) {
          size_t l2 = c->plen;
          push_index(c, i);
          if (!equal_walk(f->sub, sp__array_elem(f, (char *)a, i), sp__array_elem(f, (char *)b, i),
                          c))
            return 0;
          pop_to(c, l2);
        }
        break;
      }
      default: break;
      }
    }
    if (!eq) return 0;
    pop_to(c, len);
  }
  return 1;
}

int sp__params_equal(const sp_params *a, const sp_params *b, char *where, size_t n) {
  sp__pctx c;
  memset(&c, 0, sizeof c);
  int eq = equal_walk(sp__spec_root, (const char *)a, (const char *)b, &c);
  if (where && n) snprintf(where, n, "%s", eq ? "" : c.ptr);
  return eq;
}
