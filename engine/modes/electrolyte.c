/* spflow engine: mode electrolyte — charged colloids in an electrolyte
 * solution, with or without an external field (KAPSEL "Electrolyte").
 *
 * Model (the seed paper §4; Nakayama & Yamamoto, PRE 71, 036707 (2005);
 * Kim, Nakayama & Yamamoto, PRL 96, 208302 (2006); docs/method.md §2.3,
 * §5.3, §5.4, §7):
 *
 *   ion species a (valence z_a, Onsager coefficient G_a, D_a = kT G_a) are
 *   auxiliary densities C*_a defined everywhere; the physical density is
 *   C_a = (1 - phi) C*_a, phi = min(sum_i phi_i, 1) (the CLIPPED phi, so
 *   1 - phi >= 0 in overlaps; KAPSEL uses the unclipped sum, docs/method.md §10 item 3).
 *
 *   dC*_a/dt = div[ D_a grad C*_a + G_a z_a e C*_a (grad Psi - E(t)) ]_t
 *              - div(C*_a u)                                        (1)
 *   ( ... )_t: at the particle shells the normal component of the
 *   diffusive + migration flux is removed, J <- J - (J.n) n/|n|^2 with
 *   n = sum_i r_hat_i over shell nodes |r - a_i| < xi/2 (no ion flux into
 *   the particles); advection is not projected (as KAPSEL).
 *
 *   surface charge q_s(x) = sum_i Z_i e s_i(x), s_i = the derivative of the
 *   compact-sine profile, cos(pi (a - r)/xi) on |r - a| < xi/2 (KAPSEL's
 *   shell shape), normalised PER PARTICLE so that dV sum_x s_i = 1 exactly:
 *   each particle carries exactly Z_i e (KAPSEL normalises the whole field
 *   globally, docs/method.md §10 item 3).
 *
 *   rho_e = q_s + sum_a z_a e (1 - phi) C*_a,
 *   eps lap Psi = -rho_e  =>  Psi_k = rho_e,k / (eps K^2), Psi_0 = 0 (2)
 *
 *   du/dt + (u.grad)u = -grad p/rho + nu lap u + phi f_p
 *                       + (rho_e - q_s) (-grad Psi + E(t)) / rho          (3)
 *   M_i dV_i/dt = F^H_i + F^r_i + Q_i,   Q_i = dV sum_x q_s,i (-grad Psi + E)
 *   (and the torque of Q about the centre).
 *   DELIBERATE DEVIATION from KAPSEL: KAPSEL applies rho_e (-grad Psi + E)
 *   with the shell charge included to the fluid and lets the momentum
 *   exchange hand the particle its share.  But half of the shell lies at
 *   r > a, in fluid that is not rigid with the particle, so part of the
 *   particle's own Coulomb force drives the fluid outside the particle: the
 *   low-zeta mobility came out 18 % below Henry (a = 4, xi = 2, kappa a = 1,
 *   L = 32; 14 % at a = 6, L = 48: an error ~ 1/a).  The bound charge's
 *   force belongs to the particle: applied directly (Q_i), the same case is
 *   -4 % (mostly the finite box, see tests/electrolyte).  The ions' force
 *   acts on the fluid.  electrolyte.self_force = "fluid" restores KAPSEL's
 *   way (rho_e with q_s on the fluid, no Q_i), to reproduce KAPSEL results.  The ideal-gas
 * (osmotic) part of -sum C grad mu is a gradient and is absorbed in the pressure. E(t) = E (dc) or
 * E sin(2 pi f t) (ac).
 *
 * One step (all right-hand sides at time n, positions R^n):
 *   1. Q_i from the cached grad Psi; u^n(x) (3 inverse FFTs); advection term N_k
 *      (5 forward) as in navier_stokes; u*_k = E_nu u_k + (1 - E_nu) N_k /
 *      (nu K^2) (the fluid's exact viscous factor, fluid.c); the ions'
 *      electric force (3 forward, projected, 2/3 mask), then the
 *      electric force as an impulse u*_k += dt f_k (as KAPSEL, docs/method.md §7.2; through
 *      the viscous factor its high-k part would be damped within the step:
 *      E_m -1.6 % at a = 3, L = 16); FIX_CELL.
 *   2. each species: grad C* (3 inverse), the flux of (1) in real space,
 *      the part beyond plain diffusion J' (3 forward), and
 *        C*_k <- E_D C*_k + (1 - E_D) (i k.J'_k) / (D K^2),  E_D = exp(-D K^2 dt)
 *      (integrating factor: exact for the linear diffusive part, explicit
 *      for migration, advection and the shell projection, which is stable
 *      since inside a projected node the removed part is cancelled exactly;
 *      KAPSEL v3 uses plain explicit Euler for both u and C*).  The
 *      divergence form leaves k = 0 unchanged: dV sum_x C* is conserved
 *      exactly.
 *   3. u*(x) (3 inverse); positions (AB2), profiles at R^{n+1}; F^H, N^H from
 *      u*; velocities with F^r + Q; rigidity constraint; u_k = P[FFT u]
 *      (3 forward) — the particle step of core/ (as navier_stokes).
 *   4. Rescale: the physical totals N_a = dV sum (1 - phi) C*_a are NOT
 *      conserved by (1) when phi moves (nor exactly by the discrete shell
 *      projection), so each species is multiplied by one factor that
 *      restores its initial total (as KAPSEL, docs/method.md §7.2).  Then C*(x) (N_s
 *      inverse, needed for the rescale anyway), q_s, n, rho_e (1 forward),
 *      Psi_k and grad Psi (3 inverse) at the new positions; grad Psi is
 *      cached for the next step, Psi_k only summed for F_el.
 *   FFTs per step (r2c or c2r of the grid), per stage, and why each is needed:
 *     1. fluid      3 inverse (u^n: advection, ion advection) + 5 forward
 *                   (advection products) + 3 forward (the ions' force)   = 11
 *     2. ions       per species 3 inverse (grad C*: the shell projection
 *                   needs the diffusive flux's normal part in real space) +
 *                   3 forward (J')                                       = 6 N_s
 *     3. particles  3 inverse (u*) + 3 forward (u_k = P[FFT u])          = 6
 *     4. new state  N_s inverse (C*(x): the totals of (1 - phi) C*) + 1
 *                   forward (rho_k) + 3 inverse (grad Psi)               = 4 + N_s
 *   21 + 7 N_s: 28 salt-free, 35 with salt (no advection: 5 fewer; KAPSEL:
 *   44 / 54, it computes rho_e and Psi twice per step, docs/method.md
 *   §7.2).  This is the floor of the scheme: every transform feeds a
 *   product with a real field (flux, force, advection, the shell
 *   projection, the (1 - phi) weight) or the constraint, and none of the
 *   transformed fields is a linear combination of others.  Fewer would
 *   change the scheme, not its arithmetic: grad C* by finite differences
 *   at the shell nodes (-3 N_s), or the force added to u*(x) unprojected
 *   before the constraint (-3; the particles would see its gradient part).
 *   Memory (doubles per grid point, one spectral field = one padded real
 *   field = ~1): the fluid's 14 (u_k 3, u(x) 3, advection work 6, the FFT
 *   scratch, phi) + C*_k, C*(x) and the integrating factors (2 per species:
 *   6 with salt) + grad Psi 3 + the shell slot map 0.5 = 23.5 with salt,
 *   20.5 salt-free; elec1 (64^3, salt) measures 25.9 with the stencils and
 *   FFTW's plans (bench/).  Fluxes, forces, rho_e and Psi_k pass through
 *   the advection work, which is free outside sp__fluid_advance; q_s and n
 *   are kept on the shell nodes only.
 *   C*_k, u_k, grad Psi and the forces are kept in the 2/3 mask, so the
 *   products C* grad Psi and C* u are alias-free.  Psi_k itself is made
 *   on all modes (the potential output and F_el): truncated, it rings
 *   around the sharp shell charge (3-grid-period ripples; the
 *   Debye-Hueckel profile test deviates by 4.7 % instead of 1.2 %).  Using
 *   the untruncated gradient in the dynamics instead changes the a = 4,
 *   L = 32 mobility by 0.03 %.
 *
 * Initial ions (docs/method.md §5.3, §5.4): salt: c+ = rho_inf/(z+(z+ - z-)),
 *   c- = -rho_inf/(z-(z+ - z-)), rho_inf = kT eps/(e lambda_D)^2, plus the
 *   counter-ions of the colloids (|Z N / z+| positive ions for Z < 0,
 *   |Z N / z-| negative ions for Z > 0) spread over V_f = dV sum (1 - phi);
 *   salt-free: one species of valence -sign(Z) |z_c| with N_c = -sum Z / z_c.
 *   uniform: C* = N_a / V_f.  poisson_boltzmann: the canonical PB
 *   equilibrium of exactly these totals, C*_a = N_a exp(-z_a e Psi/kT) /
 *   (dV sum (1 - phi) exp(-z_a e Psi/kT)) with Psi from (2), solved by a
 *   Debye-Hueckel-preconditioned fixed point
 *     Psi_k <- Psi_k + (rho_k - eps K^2 Psi_k) / (eps (K^2 + kappa_max^2)),
 *   kappa_max^2 = max_x sum_a z_a^2 e^2 (1 - phi) C_a / (eps kT), until
 *   max|dPsi| <= 1e-10 max|Psi| (at most 20000 iterations, else an error).
 *   It is electroneutral by construction (the totals are fixed); with a
 *   field the field simply switches on at t = 0 (KAPSEL relaxes first).
 *
 * Conservation: after the rescale dV sum (1 - phi) C*_a equals N_a to
 *   rounding; the total charge sum Z + sum z_a N_a is 0 to rounding.
 * Free energies (docs/method.md §7.4): F_ideal = kT dV sum_a sum_x (1 - phi) C*(ln C* - 1)
 *   (nodes with C* <= 0, which truncation can produce, contribute 0);
 *   F_el = dV sum rho_e (Psi/2 - E.x), x the node position in [0, L) (as
 *   KAPSEL; the E.x part jumps when charge crosses the periodic boundary).
 * Observables (after the common ones): total_charge (particles + ions),
 *   total_ion_charge, free_energy_ideal, free_energy_electrostatic,
 *   ion_total_positive / ion_total_negative (salt) or ion_total_counterion
 *   (salt-free), mobility_x = vp_x / E_x with the field amplitude E_x (ac:
 *   it oscillates; 0 without a field or with E_x = 0), and mobility_x_<s>
 *   per species when there are several.  F^H (fh_*) excludes the Coulomb
 *   force Q on the particles' own charge.
 * Checkpoint: C*_k and C*(x) of each species (the real field is stored, not
 *   recomputed, because it is the rescaled transform, which an inverse FFT
 *   of the rescaled C*_k does not reproduce bit for bit) and the totals N_a;
 *   everything else is derived again from them and the positions.
 * Determinism: reductions per plane (grid.h), added in plane order; scatters run
 *   serially in particle order.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "electrolyte.h"
#include "modes.h"

typedef struct sp_elec {
  int ns; /* ion species: 1 (salt-free) or 2 (salt: +, -) */
  double z[2], D[2], G[2];
  double target[2]; /* N_a fixed at the start */
  double scale[2];  /* last rescale factor */
  sp_cplx *ck[2];   /* state: C*_a in Fourier space (2/3 mask) */
  double *cr[2];    /* state: C*_a(x), the transform of the rescaled ck */
  double *gpsi[3];  /* grad Psi (x) */
  /* The shell nodes (some particle's |r - a| < xi/2) in the order they are
   * first reached, with q_s and the shell normal n (sum of r_hat) there;
   * slot[r] is node r's place in that list, -1 off the shell (q_s = n = 0):
   * 4 B per node instead of four fields. */
  int32_t *slot;
  size_t nsh, capsh;
  int32_t *sh_idx; /* node index */
  double *sh_q;    /* q_s */
  double *sh_n;    /* n, 3 per shell node */
  double fpsi;     /* dV sum rho Psi/2 of the current state (sp__elec_derive) */
  /* Work fields: the fluid's advection work w[0..4] and wr, free outside
   * sp__fluid_advance (or the mode's own when the fluid has none).  rho_e,
   * Psi_k and every flux and force live there only while they are used: rho_e
   * is recomputed from q_s and C* (a few operations per node), Psi_k from
   * rho_e when the potential is an output (two FFTs per snapshot). */
  sp_cplx *w[5];
  double *wr;
  int own_work;
  double *fc, *tc; /* Coulomb force/torque on the particles' own charge */
  double *ifac[2]; /* per species: E_D = exp(-D K^2 dt) and
                      (1 - E_D)/(D K^2) per mode (0 outside the mask) */
  int pb_iter;
} sp_elec;

static sp_elec *E_(const sp_sim *s) { return (sp_elec *)s->mode_data; }

/* ---- helpers ----------------------------------------------------------------- */

static void sp__efield(const sp_sim *s, double t, double E[3]) {
  const sp_params *p = &s->p;
  const double f = p->electrolyte.field_type == SP_FIELD_DC ? 1.0
                   : p->electrolyte.field_type == SP_FIELD_AC
                       ? sin(2 * M_PI * p->electrolyte.field_frequency * t)
                       : 0.0;
  for (int d = 0; d < 3; d++)
    E[d] = f * p->electrolyte.field_E[d];
}

static inline double sp__k2(const sp_grid *g, int i, int j, int k) {
  return g->k[0][i] * g->k[0][i] + g->k[1][j] * g->k[1][j] + g->k[2][k] * g->k[2][k];
}
static inline int sp__kept(const sp_grid *g, int i, int j, int k) {
  return g->keep[0][i] && g->keep[1][j] && g->keep[2][k];
}

static inline double sp__phic(const sp_sim *s, size_t r) {
  const double ps = s->phisum[r];
  return ps > 1.0 ? 1.0 : ps;
}

/* dV sum_x w(x) f(x) with w = 1 - phi (fluid = 1) or 1 (fluid = 0); per
 * plane, then in plane order. */
static double sp__integrate(const sp_sim *s, const double *f, int fluid) {
  const sp_grid *g = &s->fl.g;
  const int ny = g->n[1], nz = g->n[2];
#pragma omp parallel for schedule(static)
  for (int il = 0; il < g->nxl; il++) {
    double acc = 0;
    for (int j = 0; j < ny; j++) {
      size_t r = sp__ridx(g, il, j, 0);
      for (int k = 0; k < nz; k++, r++)
        acc += fluid ? (1.0 - sp__phic(s, r)) * f[r] : f[r];
    }
    *sp__grid_part(g, il, 0) = acc;
  }
  double t[SP_GRID_NPART];
  sp__grid_totals(g, 0, t);
  return t[0] * g->dV;
}

/* out_k = i k_d in_k (kept modes; others 0). */
static void sp__ik(const sp_grid *g, const sp_cplx *in, sp_cplx *out, int d) {
  const int nzc = g->nzc;
  SP__FOR_LOCAL_MODES(g, pl, row) {
    const int i = row.i, j = row.j;
    size_t c = row.c;
    for (int k = 0; k < nzc; k++, c++) {
      const int keep = sp__kept(g, i, j, k);
      const double kd = d == 0 ? g->k[0][i] : d == 1 ? g->k[1][j] : g->k[2][k];
      out[c] = keep ? I * kd * in[c] : 0;
    }
  }
}

/* Zero the modes outside the 2/3 mask. */
static void sp__mask(const sp_grid *g, sp_cplx *f) {
  const int nzc = g->nzc;
  SP__FOR_LOCAL_MODES(g, pl, row) {
    const int i = row.i, j = row.j;
    size_t c = row.c;
    for (int k = 0; k < nzc; k++, c++)
      if (!sp__kept(g, i, j, k)) f[c] = 0;
  }
}

/* ---- surface charge, normals, charge density, potential ------------------- */

/* Shell weight of a stencil entry: cos(pi (a - r)/xi) on |r - a| < xi/2
 * (the derivative of the compact-sine profile, up to its constant), or -1
 * off the shell; *rr receives r. */
static inline double sp__shell_w(const sp_stencil_entry *en, double a, double xi, double *rr) {
  const double r = sqrt(en->r[0] * en->r[0] + en->r[1] * en->r[1] + en->r[2] * en->r[2]);
  *rr = r;
  return fabs(r - a) < 0.5 * xi ? cos(M_PI * (a - r) / xi) : -1.0;
}

/* q_s at node r */
static inline double sp__elec_qs_at(const sp_elec *e, size_t r) {
  const int32_t q = e->slot[r];
  return q >= 0 ? e->sh_q[q] : 0.0;
}

/* q_s and the shell normals from the stencils at the current positions
 * (the shell list, in particle and entry order: each node's sums are added
 * in the order a field would receive them). */
static int sp__elec_shell(sp_sim *s) {
  sp_elec *e = E_(s);
  const sp_grid *g = &s->fl.g;
  const double xi = s->p.particles.xi;
  for (size_t q = 0; q < e->nsh; q++)
    e->slot[e->sh_idx[q]] = -1;
  e->nsh = 0;
  /* the shell weights of each particle (sp__coupling_sums_*: the same sums on every
   * rank count) */
  double *buf = sp__coupling_sums_begin(s, 1);
  size_t nent = 0; /* shell entries: at least as many as shell nodes */
  for (int64_t i = 0; i < s->np; i++) {
    const sp_stencil_entry *en = s->ent + s->ent_off[i];
    double r;
    for (int m = 0; m < s->ent_n[i]; m++) {
      const double w = sp__shell_w(&en[m], s->rad[i], xi, &r);
      if (w >= 0) {
        *sp__coupling_sums_at(s, buf, 1, i, &en[m]) += w;
        nent++;
      }
    }
  }
  const double *ws = sp__coupling_sums_end(s, 1);
  if (nent > e->capsh) {
    int32_t *ni = sp__realloc(e->sh_idx, nent * sizeof *ni);
    if (ni) e->sh_idx = ni;
    double *nq = sp__realloc(e->sh_q, nent * sizeof *nq);
    if (nq) e->sh_q = nq;
    double *nn = sp__realloc(e->sh_n, 3 * nent * sizeof *nn);
    if (nn) e->sh_n = nn;
    if (!ni || !nq || !nn) return SP_ENOMEM;
    e->capsh = nent;
  }
  for (int64_t i = 0; i < s->np; i++) {
    const sp_stencil_entry *en = s->ent + s->ent_off[i];
    const double a = s->rad[i], Z = s->p.particles.species[s->spec[i]].charge;
    const double wsum = ws[i];
    double r;
    /* per particle: dV sum s_i = 1, so the particle carries exactly Z e */
    const double c = wsum > 0 ? Z / (g->dV * wsum) : 0;
    for (int m = 0; m < s->ent_n[i]; m++) {
      const double w = sp__shell_w(&en[m], a, xi, &r);
      if (w < 0) continue;
      int32_t q = e->slot[en[m].idx];
      if (q < 0) {
        q = (int32_t)e->nsh++;
        e->slot[en[m].idx] = q;
        e->sh_idx[q] = en[m].idx;
        e->sh_q[q] = 0;
        e->sh_n[3 * q] = e->sh_n[3 * q + 1] = e->sh_n[3 * q + 2] = 0;
      }
      e->sh_q[q] += c * w;
      for (int d = 0; d < 3; d++)
        e->sh_n[3 * q + d] += en[m].r[d] / r;
    }
  }
  return SP_OK;
}

/* rho_e at node r from q_s and cr. */
static inline double sp__elec_rho_at(const sp_sim *s, const sp_elec *e, size_t r) {
  double q = 0;
  for (int a = 0; a < e->ns; a++)
    q += e->z[a] * e->cr[a][r];
  return sp__elec_qs_at(e, r) + (1.0 - sp__phic(s, r)) * q;
}

/* rho_e(x) (total 1) or q_s(x) (total 0) into out (nodes only). */
static void sp__elec_charge(const sp_sim *s, double *out, int total) {
  const sp_elec *e = E_(s);
  const sp_grid *g = &s->fl.g;
  const int ny = g->n[1], nz = g->n[2];
#pragma omp parallel for schedule(static)
  for (int il = 0; il < g->nxl; il++)
    for (int j = 0; j < ny; j++) {
      size_t r = sp__ridx(g, il, j, 0);
      for (int k = 0; k < nz; k++, r++)
        out[r] = total ? sp__elec_rho_at(s, e, r) : sp__elec_qs_at(e, r);
    }
}
static void sp__elec_rho(const sp_sim *s, double *out) { sp__elec_charge(s, out, 1); }

/* Psi_k = rho_k / (eps K^2) on every mode, in place (rho_k on entry); with
 * fpsi, also dV sum rho Psi/2 by Parseval, dV/(2N) sum_k w eps K^2 |Psi_k|^2
 * (per plane, in plane order: collective on a distributed grid). */
static void sp__elec_poisson(sp_sim *s, sp_cplx *psik, double *fpsi) {
  const sp_grid *g = &s->fl.g;
  const double eps = s->p.electrolyte.dielectric;
  const int nzc = g->nzc;
  SP__FOR_KPLANES(g, pl) {
    double acc = 0;
    SP__FOR_KROWS(g, pl, row) {
      const int i = row.i, j = row.j;
      size_t c = row.c;
      for (int k = 0; k < nzc; k++, c++) {
        const double k2 = sp__k2(g, i, j, k);
        const sp_cplx v = k2 > 0 ? psik[c] / (eps * k2) : 0;
        psik[c] = v;
        acc += sp__hermitian_weight(g, k) * eps * k2 * (creal(v) * creal(v) + cimag(v) * cimag(v));
      }
    }
    *sp__grid_part(g, pl, 0) = acc;
  }
  if (!fpsi) return;
  double sk[SP_GRID_NPART];
  sp__grid_totals(g, 1, sk);
  *fpsi = 0.5 * g->dV * sk[0] / (double)g->ntot;
}

/* Psi_k of the current state into w[0] (rho_e passes through wr). */
static void sp__elec_psik(sp_sim *s, double *fpsi) {
  sp_elec *e = E_(s);
  sp__elec_rho(s, e->wr);
  sp__fft_r2c(s->fl.fft, e->wr, e->w[0]);
  sp__elec_poisson(s, e->w[0], fpsi);
}

/* The shell list, which can fail to grow on one rank only: every rank
 * returns the lowest failing rank's error (in *err, or in the simulation's
 * message when err is NULL, during a step). */
static int sp__elec_shell_agreed(sp_sim *s, sp_error *err) {
  sp_error own = {0};
  sp_error *er = err ? err : &own;
  int rc = sp__elec_shell(s);
  if (rc) sp__seterr(er, rc, "", "out of memory (electrolyte shell list)");
  rc = sp__comm_agree(s->comm, rc, er);
  if (rc && !err) sp__state_fail(s, rc, "step %lld: %s", (long long)s->step, own.msg);
  return rc;
}

/* Everything derived from (cr, positions): q_s, n, grad Psi and the Psi
 * part of F_el.  Used after each step and after a checkpoint load
 * (bit-identical); err as sp__elec_shell_agreed. */
static int sp__elec_derive(sp_sim *s, sp_error *err) {
  sp_elec *e = E_(s);
  int rc = sp__elec_shell_agreed(s, err);
  if (rc) return rc;
  sp__elec_psik(s, &e->fpsi);
  for (int d = 0; d < 3; d++) {
    sp__ik(&s->fl.g, e->w[0], e->w[1], d);
    sp__fft_c2r(s->fl.fft, e->w[1], e->gpsi[d]);
  }
  return SP_OK;
}

/* cr = IFFT ck, then one factor per species restores its total. */
static void sp__elec_rescale(sp_sim *s) {
  sp_elec *e = E_(s);
  const sp_grid *g = &s->fl.g;
  for (int a = 0; a < e->ns; a++) {
    sp__fft_c2r(s->fl.fft, e->ck[a], e->cr[a]);
    const double tot = sp__integrate(s, e->cr[a], 1);
    const double f = (tot != 0 && e->target[a] != 0) ? e->target[a] / tot : 1.0;
    e->scale[a] = f;
    if (f == 1.0) continue;
    sp_cplx *ck = e->ck[a];
    double *cr = e->cr[a];
#pragma omp parallel for schedule(static)
    for (size_t c = 0; c < g->ncplx; c++)
      ck[c] *= f;
#pragma omp parallel for schedule(static)
    for (size_t r = 0; r < g->nreal; r++)
      cr[r] *= f;
  }
}

/* ---- initial ion distribution ------------------------------------------------- */

/* Canonical Poisson-Boltzmann equilibrium (see the file comment). */
static int sp__elec_pb(sp_sim *s, sp_error *err) {
  sp_elec *e = E_(s);
  const sp_grid *g = &s->fl.g;
  const double kT = s->p.electrolyte.kT, eps = s->p.electrolyte.dielectric;
  const int ny = g->n[1], nz = g->n[2], nzc = g->nzc;
  /* the iterate Psi_k in w[0], rho_k in w[1], rho_e(x) in w[2] */
  double *psi = e->wr, *old = e->gpsi[0], *rho = (double *)e->w[2];
  sp_cplx *psik = e->w[0], *rk = e->w[1];
  memset(psi, 0, g->nreal * sizeof(double));
  memset(psik, 0, g->ncplx * sizeof(sp_cplx));
  const int maxit = 20000;
  const double tol = 1e-10;
  for (int it = 1; it <= maxit; it++) {
    /* Boltzmann factors, normalised to the totals */
    for (int a = 0; a < e->ns; a++) {
      double *c = e->cr[a];
      const double za = e->z[a];
#pragma omp parallel for schedule(static)
      for (size_t r = 0; r < g->nreal; r++)
        c[r] = exp(-za * psi[r] / kT);
      const double nrm = sp__integrate(s, c, 1);
      const double f = e->target[a] / nrm;
#pragma omp parallel for schedule(static)
      for (size_t r = 0; r < g->nreal; r++)
        c[r] *= f;
    }
    sp__elec_rho(s, rho);
    /* local screening bound kappa_max^2 (per plane, deterministic) */
#pragma omp parallel for schedule(static)
    for (int il = 0; il < g->nxl; il++) {
      double mx = 0;
      for (int j = 0; j < ny; j++) {
        size_t r = sp__ridx(g, il, j, 0);
        for (int k = 0; k < nz; k++, r++) {
          double q = 0;
          for (int a = 0; a < e->ns; a++)
            q += e->z[a] * e->z[a] * e->cr[a][r];
          q *= 1.0 - sp__phic(s, r);
          if (q > mx) mx = q;
        }
      }
      *sp__grid_part(g, il, 0) = mx;
    }
    double mx[SP_GRID_NPART];
    sp__grid_maxima(g, 0, mx);
    const double k2p = mx[0] / (eps * kT);
    sp__fft_r2c(s->fl.fft, rho, rk);
    SP__FOR_LOCAL_MODES(g, pl, row) {
      const int i = row.i, j = row.j;
      size_t c = row.c;
      for (int k = 0; k < nzc; k++, c++) {
        const double k2 = sp__k2(g, i, j, k);
        const int keep = sp__kept(g, i, j, k);
        if (!keep || k2 == 0) {
          psik[c] = 0;
          continue;
        }
        psik[c] += (rk[c] - eps * k2 * psik[c]) / (eps * (k2 + k2p));
      }
    }
    memcpy(old, psi, g->nreal * sizeof(double));
    sp__fft_c2r(s->fl.fft, psik, psi);
#pragma omp parallel for schedule(static)
    for (int il = 0; il < g->nxl; il++) {
      double md = 0, mp = 0;
      for (int j = 0; j < ny; j++) {
        size_t r = sp__ridx(g, il, j, 0);
        for (int k = 0; k < nz; k++, r++) {
          md = fmax(md, fabs(psi[r] - old[r]));
          mp = fmax(mp, fabs(psi[r]));
        }
      }
      *sp__grid_part(g, il, 0) = md;
      *sp__grid_part(g, il, 1) = mp;
    }
    double mm[SP_GRID_NPART];
    sp__grid_maxima(g, 0, mm);
    const double md = mm[0], mp = mm[1];
    if (!isfinite(md))
      return sp__seterr(err, SP_ENUMERIC, "/electrolyte/init_profile",
                        "Poisson-Boltzmann initialisation diverged at iteration %d", it);
    if (md <= tol * mp) {
      e->pb_iter = it;
      /* final Boltzmann distribution of the converged Psi */
      for (int a = 0; a < e->ns; a++) {
        double *c = e->cr[a];
        const double za = e->z[a];
#pragma omp parallel for schedule(static)
        for (size_t r = 0; r < g->nreal; r++)
          c[r] = exp(-za * psi[r] / kT);
        const double f = e->target[a] / sp__integrate(s, c, 1);
#pragma omp parallel for schedule(static)
        for (size_t r = 0; r < g->nreal; r++)
          c[r] *= f;
      }
      return SP_OK;
    }
  }
  return sp__seterr(err, SP_ENUMERIC, "/electrolyte/init_profile",
                    "Poisson-Boltzmann initialisation did not converge to %g in %d iterations", tol,
                    maxit);
}

/* ---- plug-in hooks --------------------------------------------------------------- */

static void sp__elec_destroy(sp_sim *s) {
  sp_elec *e = E_(s);
  if (!e) return;
  for (int a = 0; a < 2; a++) {
    sp__field_free(e->ck[a]);
    sp__field_free(e->cr[a]);
  }
  sp__free(e->slot);
  sp__free(e->sh_idx);
  sp__free(e->sh_q);
  sp__free(e->sh_n);
  for (int d = 0; d < 3; d++)
    sp__field_free(e->gpsi[d]);
  if (e->own_work) {
    for (int q = 0; q < 5; q++)
      sp__field_free(e->w[q]);
    sp__field_free(e->wr);
  }
  sp__free(e->fc);
  sp__free(e->tc);
  sp__free(e->ifac[0]);
  sp__free(e->ifac[1]);
  sp__free(e);
  s->mode_data = NULL;
}

static int sp__elec_init(sp_sim *s, sp_error *err) {
  const sp_params *p = &s->p;
  const sp_grid *g = &s->fl.g;
  sp_elec *e = sp__calloc(1, sizeof *e);
  if (!e) return sp__seterr(err, SP_ENOMEM, "", "out of memory (electrolyte)");
  s->mode_data = e;
  const double kT = p->electrolyte.kT, eps = p->electrolyte.dielectric;
  /* net colloid charge and charges by sign */
  double qneg = 0, qpos = 0;
  for (int sp = 0; sp < p->particles.nspecies; sp++) {
    const double q = p->particles.species[sp].charge * (double)p->particles.species[sp].count;
    if (q < 0)
      qneg += -q;
    else
      qpos += q;
  }
  if (p->electrolyte.has_salt) {
    e->ns = 2;
    e->z[0] = p->electrolyte.salt_valence[0];
    e->z[1] = p->electrolyte.salt_valence[1];
    e->G[0] = p->electrolyte.salt_onsager[0];
    e->G[1] = p->electrolyte.salt_onsager[1];
  } else {
    e->ns = 1;
    if (qneg > 0 && qpos > 0)
      return sp__seterr(err, SP_EINVAL, "/electrolyte/salt",
                        "salt-free electrolyte needs colloid charges of one sign");
    e->z[0] = (qpos > 0 ? -1.0 : 1.0) * p->electrolyte.counterion_valence;
    e->G[0] = p->electrolyte.counterion_onsager;
  }
  for (int a = 0; a < e->ns; a++)
    e->D[a] = kT * e->G[a];

  for (int a = 0; a < e->ns; a++) {
    e->ck[a] = sp__cfield_alloc(g);
    e->cr[a] = sp__field_alloc(g);
    if (!e->ck[a] || !e->cr[a]) goto oom;
  }
  /* the work fields: the fluid's advection work, or the mode's own */
  e->own_work = !s->fl.wr;
  for (int q = 0; q < 5; q++)
    if (!(e->w[q] = e->own_work ? sp__cfield_alloc(g) : s->fl.w[q])) goto oom;
  if (!(e->wr = e->own_work ? sp__field_alloc(g) : s->fl.wr)) goto oom;
  e->slot = sp__malloc(g->nreal * sizeof *e->slot);
  e->fc = sp__calloc(3 * (size_t)s->np + 1, sizeof(double));
  e->tc = sp__calloc(3 * (size_t)s->np + 1, sizeof(double));
  if (!e->slot || !e->fc || !e->tc) goto oom;
  for (size_t r = 0; r < g->nreal; r++)
    e->slot[r] = -1;
  for (int d = 0; d < 3; d++)
    if (!(e->gpsi[d] = sp__field_alloc(g))) goto oom;
  for (int a = 0; a < e->ns; a++) {
    e->ifac[a] = sp__malloc(2 * g->ncplx * sizeof(double));
    if (!e->ifac[a]) goto oom;
    double *ef = e->ifac[a], *gf = e->ifac[a] + g->ncplx;
    SP__FOR_LOCAL_MODES(g, pl, row) {
      const int i = row.i, j = row.j;
      for (int k = 0; k < g->nzc; k++) {
        const size_t c = row.c + (size_t)k;
        const double k2 = sp__k2(g, i, j, k), x = e->D[a] * k2 * s->dt;
        if (!sp__kept(g, i, j, k)) {
          ef[c] = gf[c] = 0;
        } else if (k2 == 0) {
          ef[c] = 1, gf[c] = 0;
        } else {
          /* (1 - e^{-x})/(D K^2) with -expm1 for accuracy at small x */
          ef[c] = exp(-x);
          gf[c] = -expm1(-x) / (e->D[a] * k2);
        }
      }
    }
  }

  /* the sums and transforms below are collective (run/sim.c, base/comm.h) */
  int arc = sp__comm_agree(s->comm, SP_OK, err);
  if (arc) return arc;

  /* totals: salt from the Debye length plus the counter-ions (docs/method.md §5.3) */
  for (size_t r = 0; r < g->nreal; r++)
    e->wr[r] = 1.0;
  /* the padding of a real row is not a node: integrate over nodes only */
  const double Vf = sp__integrate(s, e->wr, 1);
  if (!(Vf > 0))
    return sp__seterr(err, SP_EINVAL, "/particles", "no fluid volume left for the ions");
  if (e->ns == 2) {
    const double zp = e->z[0], zm = e->z[1], lD = p->electrolyte.salt_debye_length;
    const double rinf = kT * eps / (lD * lD); /* e = 1 */
    e->target[0] = rinf / (zp * (zp - zm)) * Vf + qneg / zp;
    e->target[1] = -rinf / (zm * (zp - zm)) * Vf + qpos / -zm;
  } else {
    e->target[0] = fabs(qpos - qneg) / fabs(e->z[0]);
  }

  int src = sp__elec_shell_agreed(s, err);
  if (src) return src;
  if (p->electrolyte.init_profile == SP_PROFILE_PB && (qpos > 0 || qneg > 0)) {
    int rc = sp__elec_pb(s, err);
    if (rc) return rc;
  } else {
    for (int a = 0; a < e->ns; a++)
      for (size_t r = 0; r < g->nreal; r++)
        e->cr[a][r] = e->target[a] / Vf;
  }
  for (int a = 0; a < e->ns; a++) {
    sp__fft_r2c(s->fl.fft, e->cr[a], e->ck[a]);
    sp__mask(g, e->ck[a]);
  }
  sp__elec_rescale(s);
  return sp__elec_derive(s, err);
oom:
  return sp__seterr(err, SP_ENOMEM, "", "out of memory (electrolyte fields)");
}

/* Electric body force on the fluid, the ions' part (rho_e - q_s)
 * (-grad Psi + E) / rho, into w[0..2] (projected, masked); the particles'
 * own charge is pushed directly (sp__elec_coulomb).  The charge factor
 * passes through w[3], each component through wr. */
static void sp__elec_force(sp_sim *s, const double E[3]) {
  sp_elec *e = E_(s);
  const sp_grid *g = &s->fl.g;
  const double irho = 1.0 / s->p.fluid.rho;
  const int ny = g->n[1], nz = g->n[2];
  /* self_force fluid (KAPSEL): the shell charge's force acts on the fluid */
  const double own = s->p.electrolyte.self_force == SP_SELF_FORCE_FLUID ? 0.0 : 1.0;
  double *q = (double *)e->w[3], *f = e->wr;
#pragma omp parallel for schedule(static)
  for (int il = 0; il < g->nxl; il++)
    for (int j = 0; j < ny; j++) {
      size_t r = sp__ridx(g, il, j, 0);
      for (int k = 0; k < nz; k++, r++)
        q[r] = sp__elec_rho_at(s, e, r) - own * sp__elec_qs_at(e, r);
    }
  for (int d = 0; d < 3; d++) {
    const double *gp = e->gpsi[d];
    const double Ed = E[d];
#pragma omp parallel for schedule(static)
    for (int il = 0; il < g->nxl; il++)
      for (int j = 0; j < ny; j++) {
        size_t r = sp__ridx(g, il, j, 0);
        for (int k = 0; k < nz; k++, r++)
          f[r] = q[r] * (Ed - gp[r]) * irho;
      }
    sp__fft_r2c(s->fl.fft, f, e->w[d]);
  }
  sp__fluid_project(g, e->w, 1, NULL, NULL);
}

/* One species: C*_k <- E_D C*_k + (1 - E_D) (i k.J'_k) / (D K^2). */
static void sp__elec_ions_step(sp_sim *s, int a, const double E[3]) {
  sp_elec *e = E_(s);
  const sp_grid *g = &s->fl.g;
  const double D = e->D[a], zg = e->z[a] * e->G[a];
  const int ny = g->n[1], nz = g->n[2], nzc = g->nzc;
  /* grad C*, then the flux J' in place, in wr, w[3], w[4] (i k C*_k passes
   * through w[0]); J'_k into w[0..2] */
  double *jr[3] = {e->wr, (double *)e->w[3], (double *)e->w[4]};
  for (int d = 0; d < 3; d++) {
    sp__ik(g, e->ck[a], e->w[0], d);
    sp__fft_c2r(s->fl.fft, e->w[0], jr[d]);
  }
  const double *c = e->cr[a];
#pragma omp parallel for schedule(static)
  for (int il = 0; il < g->nxl; il++)
    for (int j = 0; j < ny; j++) {
      size_t r = sp__ridx(g, il, j, 0);
      for (int k = 0; k < nz; k++, r++) {
        double dif[3], J[3];
        for (int d = 0; d < 3; d++) {
          dif[d] = D * jr[d][r];
          J[d] = dif[d] + zg * c[r] * (e->gpsi[d][r] - E[d]);
        }
        const int32_t q = e->slot[r];
        const double *n = q >= 0 ? e->sh_n + 3 * (size_t)q : NULL;
        const double n2 = n ? n[0] * n[0] + n[1] * n[1] + n[2] * n[2] : 0;
        if (n2 > 0) {
          const double jn = (J[0] * n[0] + J[1] * n[1] + J[2] * n[2]) / n2;
          for (int d = 0; d < 3; d++)
            J[d] -= jn * n[d];
        }
        for (int d = 0; d < 3; d++)
          jr[d][r] = J[d] - dif[d] - c[r] * s->fl.ur[d][r];
      }
    }
  /* J'_k, then in one pass C*_k <- E_D C*_k + G_D i k.J'_k with the factors
   * tabulated at init */
  for (int d = 0; d < 3; d++)
    sp__fft_r2c(s->fl.fft, jr[d], e->w[d]);
  sp_cplx *ck = e->ck[a];
  const double *ef = e->ifac[a], *gf = e->ifac[a] + g->ncplx;
  const sp_cplx *jx = e->w[0], *jy = e->w[1], *jz = e->w[2];
  SP__FOR_LOCAL_MODES(g, pl, row) {
    const double kx = row.kx;
    const double ky = row.ky;
    size_t cc = row.c;
    for (int k = 0; k < nzc; k++, cc++) {
      /* masked modes have ef = gf = 0; k = 0 has ef = 1, gf = 0 (i k.J'
       * vanishes there: the total of C* is conserved) */
      const sp_cplx div = I * (kx * jx[cc] + ky * jy[cc] + g->k[2][k] * jz[cc]);
      ck[cc] = ef[cc] * ck[cc] + gf[cc] * div;
    }
  }
}

/* Coulomb force and torque on each particle's own surface charge,
 * F_i = dV sum q_s,i (E - grad Psi), N_i = dV sum r x q_s,i (E - grad Psi),
 * at the current positions, added to the other forces. */
static void sp__elec_coulomb(sp_sim *s, const double E[3]) {
  sp_elec *e = E_(s);
  const double xi = s->p.particles.xi;
  /* per particle: wsum, F[3], N[3] (sp__coupling_sums_*: the same sums on every
   * rank count) */
  double *buf = sp__coupling_sums_begin(s, 7);
  for (int64_t i = 0; i < s->np; i++) {
    const sp_stencil_entry *en = s->ent + s->ent_off[i];
    const double a = s->rad[i];
    double r;
    for (int m = 0; m < s->ent_n[i]; m++) {
      const double w = sp__shell_w(&en[m], a, xi, &r);
      if (w < 0) continue;
      double *acc = sp__coupling_sums_at(s, buf, 7, i, &en[m]), *F = acc + 1, *N = acc + 4;
      acc[0] += w;
      double f[3];
      for (int d = 0; d < 3; d++)
        f[d] = w * (E[d] - e->gpsi[d][en[m].idx]);
      for (int d = 0; d < 3; d++)
        F[d] += f[d];
      N[0] += en[m].r[1] * f[2] - en[m].r[2] * f[1];
      N[1] += en[m].r[2] * f[0] - en[m].r[0] * f[2];
      N[2] += en[m].r[0] * f[1] - en[m].r[1] * f[0];
    }
  }
  const double *acc = sp__coupling_sums_end(s, 7);
  for (int64_t i = 0; i < s->np; i++) {
    const double Z = s->p.particles.species[s->spec[i]].charge, wsum = acc[7 * i];
    const double *F = acc + 7 * i + 1, *N = acc + 7 * i + 4;
    const double c = wsum > 0 ? Z / wsum : 0; /* dV q_s,i = Z w / wsum */
    for (int d = 0; d < 3; d++) {
      e->fc[3 * i + d] = c * F[d];
      e->tc[3 * i + d] = c * N[d];
    }
  }
}

/* The Coulomb force on the particles' own charge, computed at R^n at the
 * start of the step (a half-step lag in the trapezoidal rule; irrelevant
 * for steady states), added to the other forces at R^{n+1}. */
static int sp__elec_additional_forces(sp_sim *s) {
  const sp_elec *e = E_(s);
  if (s->p.electrolyte.self_force == SP_SELF_FORCE_FLUID) return SP_OK; /* on the fluid */
  for (int64_t i = 0; i < 3 * s->np; i++) {
    s->fr[i] += e->fc[i];
    if (s->p.particles.rotation) s->tr[i] += e->tc[i];
  }
  return SP_OK;
}

static int sp__elec_step(sp_sim *s) {
  sp_elec *e = E_(s);
  const int first = s->step == 0;
  const int adv = s->p.fluid.advection;
  double E[3];
  sp__efield(s, s->time, E);
  sp__elec_coulomb(s, E);
  /* 1. fluid */
  for (int d = 0; d < 3; d++)
    sp__fft_c2r(s->fl.fft, s->fl.uk[d], s->fl.ur[d]);
  /* the fluid's one update (fluid.c): advection and the exact viscous
   * factor, fused; then the force (its inputs are those of time n; it
   * reuses the advection's work fields) */
  sp__fluid_advance(&s->fl.g, s->fl.fft, s->fl.uk, adv ? s->fl.ur : NULL, s->fl.w, s->nu, s->dt,
                    s->fl.visc, 1.0);
  sp__elec_force(s, E);
  sp__thermal_fluid(&s->thermal, &s->fl.g, s->fl.uk, s->fl.visc, s->step, s->fl.state_mask, 0,
                    SP_THERMAL_STREAM_FLUID, 1.0);
  /* the electric force as an impulse, not through the viscous factor: the
   * part acting inside a particle must reach it in full (docs/method.md §7.2);
   * through the factor its high-k part is damped within the step
   * (E_m -1.6 % at a = 3, L = 16) */
  for (int d = 0; d < 3; d++) {
    sp_cplx *fk = e->w[d], *uk = s->fl.uk[d];
    const double dt = s->dt;
#pragma omp parallel for schedule(static)
    for (size_t c = 0; c < s->fl.g.ncplx; c++)
      uk[c] += dt * fk[c];
  }
  sp__fluid_fix_cell(&s->fl);
  /* 2. ions (u^n still in s->fl.ur) */
  for (int a = 0; a < e->ns; a++)
    if (e->target[a] != 0) sp__elec_ions_step(s, a, E);
  /* 3. particles: the navier_stokes blocks */
  if (s->np > 0) {
    for (int d = 0; d < 3; d++)
      sp__fft_c2r(s->fl.fft, s->fl.uk[d], s->fl.ur[d]);
    int rc = sp__particles_step(s, first);
    if (rc) return rc;
    sp__fluid_from_real(&s->fl);
  } else {
    sp__fluid_project(&s->fl.g, s->fl.uk, 1, &s->fl.ke_sum, &s->fl.div_sum);
  }
  s->step++;
  s->time += s->dt;
  /* 4. rescale and the fields of the new state */
  sp__elec_rescale(s);
  int rc = sp__elec_derive(s, NULL);
  if (rc) return rc;
  for (int a = 0; a < e->ns; a++)
    if (!isfinite(e->scale[a]))
      return sp__state_fail(s, SP_ENUMERIC, "step %lld: ion species %d blew up (total rescale %g)",
                            (long long)s->step, a, e->scale[a]);
  return sp__state_check_finite(s);
}

static int sp__elec_after_load(sp_sim *s) { return sp__elec_derive(s, NULL); }

static int sp__elec_ck_items(sp_sim *s, sp_ck_item *it, sp_ck_layout *lay) {
  sp_elec *e = E_(s);
  const sp_grid *g = &s->fl.g;
  static const char *const kn[2] = {"electrolyte/ions_k_0", "electrolyte/ions_k_1"};
  static const char *const xn[2] = {"electrolyte/ions_x_0", "electrolyte/ions_x_1"};
  int n = 0;
  for (int a = 0; a < e->ns; a++) {
    lay[n] = (sp_ck_layout){g, 0};
    it[n++] = (sp_ck_item){
        kn[a], SP_CK_F64, 4, {(uint64_t)g->n[0], (uint64_t)g->n[1], (uint64_t)g->nzc, 2}, e->ck[a]};
    lay[n] = (sp_ck_layout){g, 1};
    it[n++] = (sp_ck_item){
        xn[a], SP_CK_F64, 3, {(uint64_t)g->n[0], (uint64_t)g->n[1], (uint64_t)g->nzp, 0}, e->cr[a]};
  }
  it[n++] = (sp_ck_item){"electrolyte/ion_totals", SP_CK_F64, 1, {(uint64_t)e->ns}, e->target};
  return n;
}

/* ---- observables ------------------------------------------------------------------ */

static int sp__elec_obs_setup(sp_sim *s) {
  sp_elec *e = E_(s);
  int rc = 0;
  rc |= sp__state_add_obs(s, "total_charge", "");
  rc |= sp__state_add_obs(s, "total_ion_charge", "");
  rc |= sp__state_add_obs(s, "free_energy_ideal", "");
  rc |= sp__state_add_obs(s, "free_energy_electrostatic", "");
  if (e->ns == 2) {
    rc |= sp__state_add_obs(s, "ion_total_positive", "");
    rc |= sp__state_add_obs(s, "ion_total_negative", "");
  } else {
    rc |= sp__state_add_obs(s, "ion_total_counterion", "");
  }
  rc |= sp__state_add_obs(s, "mobility_x", "");
  if (s->p.particles.nspecies > 1)
    for (int sp = 0; sp < s->p.particles.nspecies; sp++) {
      char suf[16];
      snprintf(suf, sizeof suf, "_%d", sp);
      rc |= sp__state_add_obs(s, "mobility_x", suf);
    }
  return rc ? SP_ENOMEM : SP_OK;
}

/* F_el = dV sum rho (Psi/2 - E.x): the Psi part by Parseval, without an
 * inverse transform: dV/(2N) sum_k w eps K^2 |Psi_k|^2. */
static double sp__elec_fel(sp_sim *s, const double E[3]) {
  sp_elec *e = E_(s);
  const sp_grid *g = &s->fl.g;
  const int ny = g->n[1], nz = g->n[2];
  /* the Psi part was summed when Psi_k was made (sp__elec_poisson) */
  const double fpsi = e->fpsi;
  double fex = 0;
  if (E[0] != 0 || E[1] != 0 || E[2] != 0) {
#pragma omp parallel for schedule(static)
    for (int il = 0; il < g->nxl; il++) {
      const double x = (il + g->x0) * g->dx;
      double acc = 0;
      for (int j = 0; j < ny; j++) {
        size_t r = sp__ridx(g, il, j, 0);
        const double y = j * g->dx;
        for (int k = 0; k < nz; k++, r++)
          acc += sp__elec_rho_at(s, e, r) * (E[0] * x + E[1] * y + E[2] * k * g->dx);
      }
      *sp__grid_part(g, il, 0) = acc;
    }
    double t[SP_GRID_NPART];
    sp__grid_totals(g, 0, t);
    fex = t[0] * g->dV;
  }
  return fpsi - fex;
}

static int sp__elec_observe(sp_sim *s, double *v) {
  sp_elec *e = E_(s);
  const sp_grid *g = &s->fl.g;
  const double kT = s->p.electrolyte.kT;
  int n = 0;
  double tot[2] = {0, 0}, qion = 0;
  for (int a = 0; a < e->ns; a++) {
    tot[a] = sp__integrate(s, e->cr[a], 1);
    qion += e->z[a] * tot[a];
  }
  double *qsf = (double *)e->w[1];
  sp__elec_charge(s, qsf, 0);
  const double qs = sp__integrate(s, qsf, 0);
  /* F_ideal: c ln c - c per species, on the fluid part (summed in w[1]) */
  double *fsum = (double *)e->w[1];
  for (int a = 0; a < e->ns; a++) {
    const double *c = e->cr[a];
#pragma omp parallel for schedule(static)
    for (size_t r = 0; r < g->nreal; r++)
      e->wr[r] = c[r] > 0 ? c[r] * (log(c[r]) - 1.0) : 0.0;
    if (a == 0)
      memcpy(fsum, e->wr, g->nreal * sizeof(double));
    else
      for (size_t r = 0; r < g->nreal; r++)
        fsum[r] += e->wr[r];
  }
  const double fid = kT * sp__integrate(s, fsum, 1);
  double E[3];
  sp__efield(s, s->time, E);
  v[n++] = qs + qion;
  v[n++] = qion;
  v[n++] = fid;
  v[n++] = sp__elec_fel(s, E);
  for (int a = 0; a < e->ns; a++)
    v[n++] = tot[a];
  /* mobility: the field amplitude (ac: the mobility oscillates); 0 without E_x */
  const double Ex = s->p.electrolyte.field_type != SP_FIELD_NONE ? s->p.electrolyte.field_E[0] : 0;
  const int nsp = s->p.particles.nspecies;
  for (int sp = -1; sp < (nsp > 1 ? nsp : 0); sp++) {
    double vx = 0;
    int64_t cnt = 0;
    for (int64_t i = 0; i < s->np; i++)
      if (sp < 0 || s->spec[i] == sp) {
        vx += s->vel[3 * i];
        cnt++;
      }
    v[n++] = (Ex != 0 && cnt) ? vx / (double)cnt / Ex : 0.0;
  }
  return SP_OK;
}

/* Snapshot fields: the charge density rho_e, the potential Psi, and the
 * physical ion concentrations (1 - phi) C*_a as ion_0, ion_1. */
static int sp__elec_fields(sp_sim *s, int want, sp_field_sink sink, void *ud) {
  sp_elec *e = E_(s);
  const sp_grid *g = &s->fl.g;
  int rc = SP_OK;
  if (want & SP_OUT_CHARGE) {
    sp__elec_rho(s, e->wr);
    const double *f[3] = {e->wr, NULL, NULL};
    rc = sink(ud, "charge", 1, f, 0);
    if (rc) return rc;
  }
  if (want & SP_OUT_POTENTIAL) {
    sp__elec_psik(s, NULL);
    sp__fft_c2r(s->fl.fft, e->w[0], s->fl.ur[0]);
    const double *f[3] = {s->fl.ur[0], NULL, NULL};
    rc = sink(ud, "potential", 1, f, 0);
    if (rc) return rc;
  }
  if (want & SP_OUT_IONS) {
    static const char *const names[2] = {"ion_0", "ion_1"};
    for (int a = 0; a < e->ns; a++) {
      const double *c = e->cr[a];
      for (size_t q = 0; q < g->nreal; q++)
        s->fl.ur[1][q] = (1 - sp__phic(s, q)) * c[q];
      const double *f[3] = {s->fl.ur[1], NULL, NULL};
      rc = sink(ud, names[a], 1, f, 0);
      if (rc) return rc;
    }
  }
  return SP_OK;
}

/* The step owns s->mode_data from init on; destroy frees it. */
const sp_mode_ops sp__electrolyte_ops = {
    .init = sp__elec_init,
    .step = sp__elec_step,
    .destroy = sp__elec_destroy,
    .obs_setup = sp__elec_obs_setup,
    .observe = sp__elec_observe,
    .ck_items = sp__elec_ck_items,
    .after_load = sp__elec_after_load,
    .additional_forces = sp__elec_additional_forces,
    .fields = sp__elec_fields,
};

/* ---- introspection (electrolyte.h) --------------------------------------------- */

static sp_elec *sp__elec_of(const sp_sim *s) {
  return (s && s->mode_ops == &sp__electrolyte_ops) ? (sp_elec *)s->mode_data : NULL;
}
int sp__elec_nspecies(const sp_sim *s) {
  sp_elec *e = sp__elec_of(s);
  return e ? e->ns : 0;
}
double sp__elec_valence(const sp_sim *s, int a) {
  sp_elec *e = sp__elec_of(s);
  return (e && a >= 0 && a < e->ns) ? e->z[a] : 0;
}
const double *sp__elec_ions(const sp_sim *s, int a) {
  sp_elec *e = sp__elec_of(s);
  return (e && a >= 0 && a < e->ns) ? e->cr[a] : NULL;
}
int sp__elec_surface_charge(const sp_sim *s, double *out) {
  if (!sp__elec_of(s)) return SP_EINVAL;
  sp__elec_charge(s, out, 0);
  return SP_OK;
}
int sp__elec_charge_density(const sp_sim *s, double *out) {
  if (!sp__elec_of(s)) return SP_EINVAL;
  sp__elec_rho(s, out);
  return SP_OK;
}
int sp__elec_potential(sp_sim *s, double *out) {
  sp_elec *e = sp__elec_of(s);
  if (!e) return SP_EINVAL;
  sp__elec_psik(s, NULL);
  sp__fft_c2r(s->fl.fft, e->w[0], out);
  return SP_OK;
}
double sp__elec_total(const sp_sim *s, int a) {
  sp_elec *e = sp__elec_of(s);
  return (e && a >= 0 && a < e->ns) ? sp__integrate(s, e->cr[a], 1) : 0;
}
double sp__elec_target(const sp_sim *s, int a) {
  sp_elec *e = sp__elec_of(s);
  return (e && a >= 0 && a < e->ns) ? e->target[a] : 0;
}
int sp__elec_pb_iterations(const sp_sim *s) {
  sp_elec *e = sp__elec_of(s);
  return e ? e->pb_iter : 0;
}
