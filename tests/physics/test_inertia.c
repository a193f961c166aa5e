/* Fluid inertia of a moving sphere (issue 19): one sphere pulled by a
 * constant force through a periodic box (a = 4, xi = 2, FIX_CELL; 48^3,
 * L/a = 12, and 32^3, L/a = 8), against the periodic Oseen drag
 * (tests/data/oseen/: oseen_lattice.c, the point force and the sphere with
 * a uniform traction; oseen_galerkin.c, the sphere with its traction solved
 * for in spherical harmonics l <= 3).
 *
 * In the Stokes approximation the lab-frame problem with a moving sphere
 * is exactly the Oseen problem in the sphere's frame, so the steady field
 * of a point force moving at U is, mode by mode,
 *   u_k = (N / V) P_k F e^{-i k.R} / (eta k^2 - i rho k.U)
 * (N grid points, the engine's unnormalised FFT), and for a sphere of
 * radius a with a uniform traction: times j0(k a).
 *   - oseen_modes (CI): at Re = 0.94 the lowest modes of the SP field
 *     match this within 1.5 % in magnitude and 0.08 rad in phase, while
 *     the Stokes (U = 0) response is off by 0.24-0.37 rad: the unsteady
 *     dynamics of the moving profile is right.
 *   - drag_re01_stokes, drag_re01_ns (slow): at Re = 0.1 the increase is
 *     within 3e-4 of the solved-traction sum's 2.7e-4 (measured 2.6e-4
 *     Stokes, 1.1e-4 NS).
 *   - drag_re1_stokes (slow, L/a = 12) and drag_re1_stokes_l8 (CI): at
 *     Re ~ 1 the increase within 10 % of the solved-traction sum's
 *     (measured +2.225 % vs +2.169 % at Re 0.944; +1.251 % vs +1.188 % at
 *     L/a = 8, Re 1.027).
 *   - drag_re1_ns (slow): full Navier-Stokes, bounded only (see there).
 * Why the earlier references were off (issue 19): the point-force sum
 * (+6.3 % at L/a = 12, Re 0.94) ignores the sphere's size -- at L = 12 a
 * the Oseen length nu/U ~ L/2, so the sum is carried by the lowest modes,
 * k a = 0.5-1.5, where the form factor j0(k a)^2 is 0.9-0.4; the uniform
 * traction sum (+2.94 %) ignores that the Oseen term makes the traction
 * fore-aft asymmetric, which in a periodic box lowers the drag at the same
 * order, O(Re^2), as the symmetric part raises it (oseen_galerkin.c). */
#include "phys_util.h"
#include "sim.h"
#include "sp_test.h"

enum { NB = 48 };
static const double A = 4, XI = 2;

static sp_sim *pulled(int nb, double F, int adv, sp_params *p) {
  *p = one_sphere(nb, A, XI);
  p->fluid.advection = adv;
  p->particles.species[0].force[0] = F;
  sp_error err;
  sp_sim *s = sp_sim_create(p, &(sp_sim_opts){.threads = test_threads()}, &err);
  if (!s) fprintf(stderr, "create: %s\n", err.msg);
  return s;
}

SP_TEST(oseen_modes) {
  const double F = 11.6; /* Re ~ 0.94 */
  sp_params p;
  sp_sim *s = pulled(NB, F, 0, &p);
  ASSERT(s);
  const double lambda = pow(2 * M_PI / NB, 2);
  while (sp_sim_time(s) < 4.0 / lambda)
    ASSERT(sp_sim_step(s, 1) == SP_OK);
  double R[3], v[3];
  sp_sim_get_particles(s, R, v, NULL, NULL, NULL);
  const double U = v[0], V = (double)NB * NB * NB;
  fprintf(stderr, "U = %.5f, Re = %.3f\n", U, 2 * A * U);
  ASSERT(2 * A * U > 0.85 && 2 * A * U < 1.05);
  const int ks[][3] = {{1, 1, 0}, {1, 0, 1}, {1, 1, 1}, {1, 2, 0}};
  const sp_grid *g = &s->fl.g;
  for (int q = 0; q < 4; q++) {
    const int i = ks[q][0], j = ks[q][1], k = ks[q][2];
    const double kx = 2 * M_PI * i / NB, ky = 2 * M_PI * j / NB, kz = 2 * M_PI * k / NB;
    const double k2 = kx * kx + ky * ky + kz * kz, ka = sqrt(k2) * A;
    const double complex base = (double)g->ntot / V * (1 - kx * kx / k2) * F * sin(ka) / ka *
                                cexp(-I * (kx * R[0] + ky * R[1] + kz * R[2]));
    const double complex oseen = base / (k2 - I * kx * U), stokes = base / k2;
    const double complex u = s->fl.uk[0][sp__grid_kat(g, i, j, k)];
    fprintf(stderr,
            "k = (%d,%d,%d) k a = %.2f: SP / (Oseen x j0) = %.4f at %+.4f rad; SP / (Stokes x j0) "
            "at %+.4f rad\n",
            i, j, k, ka, cabs(u / oseen), carg(u / oseen), carg(u / stokes));
    ASSERT_MSG(fabs(cabs(u / oseen) - 1) <= 0.015, "mode (%d,%d,%d): |SP / Oseen| = %.4f", i, j, k,
               cabs(u / oseen));
    ASSERT_MSG(fabs(carg(u / oseen)) <= 0.08, "mode (%d,%d,%d): phase %.4f rad", i, j, k,
               carg(u / oseen));
  }
  sp_sim_destroy(s);
  sp_params_free(&p);
  return 0;
}

/* The periodic Oseen references at L/a, interpolated in Re: col 0 the
 * point force and col 1 the uniform-traction sphere
 * (tests/data/oseen/oseen_lattice.csv: L_over_a,Re,K0,K_ratio,
 * K_ratio_sphere), col 2 the sphere with its traction solved for, l <= 3
 * (tests/data/oseen/oseen_galerkin.csv: L_over_a,Re,nc,K0_l0,K0,
 * K_ratio_l0,K_ratio; the nc = 48 rows, converged in nc to 2e-5). */
static double oseen_ref(double L_over_a, double re, int col) {
  FILE *f = fopen(col < 2 ? SP_SOURCE_DIR "/tests/data/oseen/oseen_lattice.csv"
                          : SP_SOURCE_DIR "/tests/data/oseen/oseen_galerkin.csv",
                  "r");
  if (!f) return NAN;
  char line[512];
  double x[64], y[64];
  int n = 0;
  while (fgets(line, sizeof line, f) && n < 64) {
    double l, r, c3, c4, c5, c6, c7;
    const int nf = sscanf(line, "%lf,%lf,%lf,%lf,%lf,%lf,%lf", &l, &r, &c3, &c4, &c5, &c6, &c7);
    if (l != L_over_a) continue;
    if (col < 2 && nf == 5) {
      x[n] = r;
      y[n++] = col ? c5 : c4;
    } else if (col == 2 && nf == 7 && c3 == 48) {
      x[n] = r;
      y[n++] = c7;
    }
  }
  fclose(f);
  return n >= 4 ? ref_interp(x, y, n, re) : NAN;
}

/* K(Re)/K(0) at force F, equations adv, box nb^3; refs at L/a = nb/a
 * interpolated in Re */
static int drag_ratio(int nb, double F, int adv, double *ratio, double *re, double ref[3]) {
  double U[2];
  const double f[2] = {0.05, F};
  for (int c = 0; c < 2; c++) {
    sp_params p;
    sp_sim *s = pulled(nb, f[c], adv, &p);
    ASSERT(s);
    steady st;
    ASSERT(run_steady(s, nb, 0, 0, &st) == 0);
    U[c] = st.U;
    sp_sim_destroy(s);
    sp_params_free(&p);
  }
  *ratio = (F / U[1]) / (f[0] / U[0]);
  *re = 2 * A * U[1];
  for (int col = 0; col < 3; col++)
    ref[col] = oseen_ref(nb / A, *re, col);
  ASSERT(isfinite(ref[0]) && isfinite(ref[1]) && isfinite(ref[2]));
  fprintf(stderr,
          "%s, L/a = %g, Re = %.3f: K(Re)/K(0) = %.5f; periodic Oseen: point force %.5f, "
          "sphere with uniform traction %.5f, sphere with its traction solved %.5f\n",
          adv ? "full Navier-Stokes" : "Stokes approximation", nb / A, *re, *ratio, ref[0], ref[1],
          ref[2]);
  return 0;
}

static int small_re(int adv) {
  double r, re, ref[3];
  if (drag_ratio(NB, 1.2, adv, &r, &re, ref)) return 1;
  ASSERT_MSG(fabs((r - 1) - (ref[2] - 1)) <= 3e-4, "Re = %.3f: increase %.2e, reference %.2e", re,
             r - 1, ref[2] - 1);
  return 0;
}
SP_TEST(drag_re01_stokes) { return small_re(0); }
SP_TEST(drag_re01_ns) { return small_re(1); }
/* Re ~ 1, Stokes approximation (= the Oseen problem): the increase within
 * 10 % of the solved-traction Oseen sum's (the target). */
static int re1_stokes(int nb, double F) {
  double r, re, ref[3];
  if (drag_ratio(nb, F, 0, &r, &re, ref)) return 1;
  ASSERT_MSG(fabs((r - 1) - (ref[2] - 1)) <= 0.10 * (ref[2] - 1),
             "Re = %.3f: increase %.4f, Oseen (solved traction) %.4f", re, r - 1, ref[2] - 1);
  return 0;
}
SP_TEST(drag_re1_stokes) { return re1_stokes(NB, 11.6); }
/* the second box, L/a = 8 (32^3; CI) */
SP_TEST(drag_re1_stokes_l8) { return re1_stokes(32, 14.6); }
/* Re ~ 1, full Navier-Stokes: in a periodic array the increase is O(Re^2)
 * (Hill, Koch & Ladd 2001), and at that order the convective term near the
 * sphere, (u - U).grad u in the sphere's frame, contributes as much as the
 * Oseen term -U.grad u: the Oseen sum is not its leading order, only a
 * bound.  Asserted: positive and below the Oseen sum (the convective part
 * lowers it: u ~ U near the sphere cancels part of the Oseen advection). */
SP_TEST(drag_re1_ns) {
  double r, re, ref[3];
  if (drag_ratio(NB, 11.6, 1, &r, &re, ref)) return 1;
  ASSERT_MSG(r > 1 && r < ref[2], "Re = %.3f: ratio %.4f, Oseen (solved traction) %.4f", re, r,
             ref[2]);
  return 0;
}

SP_TEST_MAIN(T(oseen_modes), T(drag_re01_stokes), T(drag_re01_ns), T(drag_re1_stokes),
             T(drag_re1_stokes_l8), T(drag_re1_ns))
