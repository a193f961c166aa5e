/* spflow engine: mode electrolyte, introspection for tests and benchmarks.
 * The mode itself plugs in through sp__electrolyte_ops (sim.h, modes.h). */
#ifndef SPFLOW_ELECTROLYTE_H
#define SPFLOW_ELECTROLYTE_H

#include "sim.h"

/* Number of ion species (1 salt-free, 2 with salt); 0 if s is not an
 * electrolyte simulation. */
int sp__elec_nspecies(const sp_sim *s);
/* Valence z_a and Onsager coefficient of species a. */
double sp__elec_valence(const sp_sim *s, int a);
/* Auxiliary concentration C*_a(x) of the current state (real field,
 * g.nreal doubles; the physical concentration is (1 - phi) C*). */
const double *sp__elec_ions(const sp_sim *s, int a);
/* Surface charge density q_s(x) of the current state into out (g.nreal
 * doubles, nodes only; kept on the shell nodes alone). */
int sp__elec_surface_charge(const sp_sim *s, double *out);
/* Total charge density rho_e(x) of the current state into out (g.nreal
 * doubles, nodes only; recomputed from q_s and C*, not stored). */
int sp__elec_charge_density(const sp_sim *s, double *out);
/* Potential Psi(x) of the current state into out (g.nreal doubles); one
 * forward and one inverse FFT (Psi_k is not kept). */
int sp__elec_potential(sp_sim *s, double *out);
/* dV sum (1 - phi) C*_a: the number of ions of species a now, and the
 * number fixed at the start. */
double sp__elec_total(const sp_sim *s, int a);
double sp__elec_target(const sp_sim *s, int a);
/* Iterations the Poisson-Boltzmann initialisation took (0 for uniform). */
int sp__elec_pb_iterations(const sp_sim *s);

#endif
