/* FFT, spectral operators and the smoothed profile, tested by their
 * properties. */
#include "sp_core.h"
#include "sp_test.h"

typedef struct {
  sp_grid g;
  sp_fft *f;
} fix;

/* The exact viscous factor mode by mode, u_k <- E u_k + (1 - E)/(nu K^2) N_k
 * with E = exp(-nu K^2 dt) (nk may be NULL: Stokes; k = 0 gets u_0 += dt
 * N_0): the straightforward form of what sp__fluid_advance computes with
 * tabulated factors, kept here as its reference. */
static void ref_viscous(const sp_grid *g, sp_cplx *u[3], sp_cplx *const nk[3], double nu,
                        double dt) {
  const int nzc = g->nzc;
  SP__FOR_LOCAL_MODES(g, pl, row) {
    const double kx = row.kx, ky = row.ky;
    size_t c = row.c;
    for (int k = 0; k < nzc; k++, c++) {
      const double kz = g->k[2][k];
      const double k2 = kx * kx + ky * ky + kz * kz;
      if (k2 == 0) {
        if (nk)
          for (int d = 0; d < 3; d++)
            u[d][c] += dt * nk[d][c];
        continue;
      }
      const double nuk2 = nu * k2;
      const double e = exp(-nuk2 * dt);
      /* (1 - E)/(nu K^2) without cancellation for small nu K^2 dt */
      const double phi1 = -expm1(-nuk2 * dt) / nuk2;
      for (int d = 0; d < 3; d++) {
        sp_cplx v = e * u[d][c];
        if (nk) v += phi1 * nk[d][c];
        u[d][c] = v;
      }
    }
  }
}

static int fix_init(fix *x, int nx, int ny, int nz, double dx) {
  sp_error err;
  int n[3] = {nx, ny, nz};
  if (sp__grid_init(&x->g, n, dx, &err)) return 1;
  x->f = sp__fft_create(&x->g, 2, &err);
  return x->f == NULL;
}
static void fix_free(fix *x) {
  sp__fft_destroy(x->f);
  sp__grid_free(&x->g);
}

static double node(const sp_grid *g, int d, int i) { return i * g->dx + 0 * d; }

/* r2c then c2r returns the input (c2r is normalised). */
SP_TEST(round_trip) {
  fix x;
  ASSERT(fix_init(&x, 12, 10, 8, 0.5) == 0);
  double *a = sp__field_alloc(&x.g), *b = sp__field_alloc(&x.g);
  sp_cplx *c = sp__cfield_alloc(&x.g);
  sp_rng r;
  sp__rng_seed(&r, 7);
  for (int i = 0; i < 12; i++)
    for (int j = 0; j < 10; j++)
      for (int k = 0; k < 8; k++)
        a[sp__ridx(&x.g, i, j, k)] = sp__rng_uniform(&r) - 0.5;
  sp__fft_r2c(x.f, a, c);
  sp__fft_c2r(x.f, c, b);
  double err = 0;
  for (int i = 0; i < 12; i++)
    for (int j = 0; j < 10; j++)
      for (int k = 0; k < 8; k++) {
        size_t q = sp__ridx(&x.g, i, j, k);
        err = fmax(err, fabs(a[q] - b[q]));
      }
  ASSERT(err < 1e-14);
  /* the k = 0 coefficient is N times the mean */
  double mean = 0;
  for (int i = 0; i < 12; i++)
    for (int j = 0; j < 10; j++)
      for (int k = 0; k < 8; k++)
        mean += a[sp__ridx(&x.g, i, j, k)];
  ASSERT_NEAR(creal(c[0]), mean, 1e-12);
  sp__field_free(a);
  sp__field_free(b);
  sp__field_free(c);
  fix_free(&x);
  return 0;
}

/* d/dx sin(2 pi m x / L) through i k is exact to round-off, along each
 * axis, on a non-cubic grid. */
SP_TEST(derivative_sine) {
  fix x;
  ASSERT(fix_init(&x, 16, 12, 20, 0.7) == 0);
  const sp_grid *g = &x.g;
  double *a = sp__field_alloc(g), *b = sp__field_alloc(g);
  sp_cplx *c = sp__cfield_alloc(g);
  for (int d = 0; d < 3; d++) {
    const int m = 3;
    const double kk = 2 * M_PI * m / g->L[d];
    for (int i = 0; i < g->n[0]; i++)
      for (int j = 0; j < g->n[1]; j++)
        for (int k = 0; k < g->n[2]; k++) {
          int id[3] = {i, j, k};
          a[sp__ridx(g, i, j, k)] = sin(kk * node(g, d, id[d]));
        }
    sp__fft_r2c(x.f, a, c);
    for (int i = 0; i < g->n[0]; i++)
      for (int j = 0; j < g->n[1]; j++)
        for (int k = 0; k < g->nzc; k++) {
          double kv[3] = {g->k[0][i], g->k[1][j], g->k[2][k]};
          c[sp__cidx(g, i, j, k)] *= I * kv[d];
        }
    sp__fft_c2r(x.f, c, b);
    double err = 0;
    for (int i = 0; i < g->n[0]; i++)
      for (int j = 0; j < g->n[1]; j++)
        for (int k = 0; k < g->n[2]; k++) {
          int id[3] = {i, j, k};
          err = fmax(err, fabs(b[sp__ridx(g, i, j, k)] - kk * cos(kk * node(g, d, id[d]))));
        }
    ASSERT_MSG(err < 1e-12 * kk * 10, "axis %d: derivative error %g", d, err);
  }
  sp__field_free(a);
  sp__field_free(b);
  sp__field_free(c);
  fix_free(&x);
  return 0;
}

/* The Leray projection of a random field leaves |k.u_k| / (|k||u_k|) at
 * round-off and max |div u(x)| below 1e-12; projecting twice changes
 * nothing (idempotent). */
SP_TEST(projection_divergence) {
  fix x;
  ASSERT(fix_init(&x, 16, 16, 16, 1.0) == 0);
  const sp_grid *g = &x.g;
  sp_cplx *u[3], *v[3];
  double *r = sp__field_alloc(g);
  sp_rng rg;
  sp__rng_seed(&rg, 3);
  for (int d = 0; d < 3; d++) {
    u[d] = sp__cfield_alloc(g);
    v[d] = sp__cfield_alloc(g);
    for (int i = 0; i < 16; i++)
      for (int j = 0; j < 16; j++)
        for (int k = 0; k < 16; k++)
          r[sp__ridx(g, i, j, k)] = sp__rng_uniform(&rg) - 0.5;
    sp__fft_r2c(x.f, r, u[d]);
  }
  double ke, dv;
  sp__fluid_project(g, u, 1, &ke, &dv);
  /* real-space divergence */
  sp_cplx *dk = sp__cfield_alloc(g);
  for (size_t q = 0; q < g->ncplx; q++)
    dk[q] = 0;
  for (int i = 0; i < 16; i++)
    for (int j = 0; j < 16; j++)
      for (int k = 0; k < g->nzc; k++) {
        size_t q = sp__cidx(g, i, j, k);
        dk[q] = I * (g->k[0][i] * u[0][q] + g->k[1][j] * u[1][q] + g->k[2][k] * u[2][q]);
      }
  sp__fft_c2r(x.f, dk, r);
  double maxdiv = 0, maxu = 0;
  for (int i = 0; i < 16; i++)
    for (int j = 0; j < 16; j++)
      for (int k = 0; k < 16; k++)
        maxdiv = fmax(maxdiv, fabs(r[sp__ridx(g, i, j, k)]));
  for (int d = 0; d < 3; d++) {
    sp__fft_c2r(x.f, u[d], r);
    for (size_t q = 0; q < g->nreal; q++)
      maxu = fmax(maxu, fabs(r[q]));
  }
  ASSERT(maxu > 0.05);
  ASSERT_MSG(maxdiv < 1e-12, "max |div u| = %g", maxdiv);
  ASSERT_MSG(dv / g->ntot < 1e-12, "divergence bound %g", dv / g->ntot);
  for (int d = 0; d < 3; d++)
    memcpy(v[d], u[d], g->ncplx * sizeof(sp_cplx));
  sp__fluid_project(g, v, 1, NULL, NULL);
  double diff = 0;
  for (int d = 0; d < 3; d++)
    for (size_t q = 0; q < g->ncplx; q++)
      diff = fmax(diff, cabs(v[d][q] - u[d][q]));
  ASSERT_MSG(diff < 1e-13, "projection not idempotent: %g", diff);
  for (int d = 0; d < 3; d++) {
    sp__field_free(u[d]);
    sp__field_free(v[d]);
  }
  sp__field_free(dk);
  sp__field_free(r);
  fix_free(&x);
  return 0;
}

/* Parseval: sum_x f^2 = (1/N) sum_k w |f_k|^2 over the half spectrum. */
SP_TEST(parseval) {
  fix x;
  ASSERT(fix_init(&x, 10, 14, 12, 1.0) == 0);
  const sp_grid *g = &x.g;
  double *a = sp__field_alloc(g);
  sp_cplx *c = sp__cfield_alloc(g);
  sp_rng rg;
  sp__rng_seed(&rg, 11);
  double sx = 0;
  for (int i = 0; i < 10; i++)
    for (int j = 0; j < 14; j++)
      for (int k = 0; k < 12; k++) {
        double v = sp__rng_normal(&rg);
        a[sp__ridx(g, i, j, k)] = v;
        sx += v * v;
      }
  sp__fft_r2c(x.f, a, c);
  double sk = 0;
  for (int i = 0; i < 10; i++)
    for (int j = 0; j < 14; j++)
      for (int k = 0; k < g->nzc; k++) {
        sp_cplx z = c[sp__cidx(g, i, j, k)];
        sk += sp__hermitian_weight(g, k) * (creal(z) * creal(z) + cimag(z) * cimag(z));
      }
  ASSERT_REL(sk / g->ntot, sx, 1e-13);
  sp__field_free(a);
  sp__field_free(c);
  fix_free(&x);
  return 0;
}

/* FFT(a f + b h) = a FFT f + b FFT h. */
SP_TEST(linearity) {
  fix x;
  ASSERT(fix_init(&x, 8, 8, 10, 1.0) == 0);
  const sp_grid *g = &x.g;
  double *f = sp__field_alloc(g), *h = sp__field_alloc(g), *s = sp__field_alloc(g);
  sp_cplx *cf = sp__cfield_alloc(g), *ch = sp__cfield_alloc(g), *cs = sp__cfield_alloc(g);
  sp_rng rg;
  sp__rng_seed(&rg, 5);
  for (int i = 0; i < 8; i++)
    for (int j = 0; j < 8; j++)
      for (int k = 0; k < 10; k++) {
        size_t q = sp__ridx(g, i, j, k);
        f[q] = sp__rng_uniform(&rg);
        h[q] = sp__rng_uniform(&rg);
        s[q] = 2.5 * f[q] - 1.5 * h[q];
      }
  sp__fft_r2c(x.f, f, cf);
  sp__fft_r2c(x.f, h, ch);
  sp__fft_r2c(x.f, s, cs);
  double e = 0;
  for (size_t q = 0; q < g->ncplx; q++)
    e = fmax(e, cabs(cs[q] - (2.5 * cf[q] - 1.5 * ch[q])));
  ASSERT(e < 1e-12);
  sp__field_free(f);
  sp__field_free(h);
  sp__field_free(s);
  sp__field_free(cf);
  sp__field_free(ch);
  sp__field_free(cs);
  fix_free(&x);
  return 0;
}

/* A shift by one node along x multiplies coefficients by e^{-i k_x dx}. */
SP_TEST(shift_phase) {
  fix x;
  ASSERT(fix_init(&x, 8, 6, 8, 1.3) == 0);
  const sp_grid *g = &x.g;
  double *f = sp__field_alloc(g), *h = sp__field_alloc(g);
  sp_cplx *cf = sp__cfield_alloc(g), *ch = sp__cfield_alloc(g);
  sp_rng rg;
  sp__rng_seed(&rg, 9);
  for (int i = 0; i < 8; i++)
    for (int j = 0; j < 6; j++)
      for (int k = 0; k < 8; k++)
        f[sp__ridx(g, i, j, k)] = sp__rng_uniform(&rg);
  for (int i = 0; i < 8; i++)
    for (int j = 0; j < 6; j++)
      for (int k = 0; k < 8; k++)
        h[sp__ridx(g, (i + 1) % 8, j, k)] = f[sp__ridx(g, i, j, k)];
  sp__fft_r2c(x.f, f, cf);
  sp__fft_r2c(x.f, h, ch);
  double e = 0;
  for (int i = 0; i < 8; i++)
    for (int j = 0; j < 6; j++)
      for (int k = 0; k < g->nzc; k++) {
        size_t q = sp__cidx(g, i, j, k);
        e = fmax(e, cabs(ch[q] - cf[q] * cexp(-I * g->k[0][i] * g->dx)));
      }
  ASSERT(e < 1e-12);
  sp__field_free(f);
  sp__field_free(h);
  sp__field_free(cf);
  sp__field_free(ch);
  fix_free(&x);
  return 0;
}

/* A decaying shear wave u_x = A sin(k y) follows exp(-nu k^2 t) to 1e-10
 * relative under the Stokes update, and the nonlinear term of a single
 * shear wave vanishes (u.grad u = 0), so the full update agrees too. */
SP_TEST(shear_wave_decay) {
  fix x;
  ASSERT(fix_init(&x, 16, 32, 8, 1.0) == 0);
  const sp_grid *g = &x.g;
  const double nu = 0.7, dt = 0.05, A = 0.1;
  const double ky = 2 * M_PI * 2 / g->L[1];
  sp_cplx *u[3], *nk[3];
  double *ur[3], *wr = sp__field_alloc(g);
  sp_cplx *wc = sp__cfield_alloc(g);
  for (int d = 0; d < 3; d++) {
    u[d] = sp__cfield_alloc(g);
    nk[d] = sp__cfield_alloc(g);
    ur[d] = sp__field_alloc(g);
  }
  for (int i = 0; i < 16; i++)
    for (int j = 0; j < 32; j++)
      for (int k = 0; k < 8; k++)
        ur[0][sp__ridx(g, i, j, k)] = A * sin(ky * j * g->dx);
  sp__fft_r2c(x.f, ur[0], u[0]);
  const int steps = 200;
  for (int s = 0; s < steps; s++) {
    for (int d = 0; d < 3; d++)
      sp__fft_c2r(x.f, u[d], ur[d]);
    sp__fluid_nonlinear(g, x.f, ur, nk, wr, wc);
    ref_viscous(g, u, nk, nu, dt);
  }
  for (int d = 0; d < 3; d++)
    sp__fft_c2r(x.f, u[d], ur[d]);
  const double amp = A * exp(-nu * ky * ky * dt * steps);
  double e = 0;
  for (int i = 0; i < 16; i++)
    for (int j = 0; j < 32; j++)
      for (int k = 0; k < 8; k++)
        e = fmax(e, fabs(ur[0][sp__ridx(g, i, j, k)] - amp * sin(ky * j * g->dx)));
  ASSERT(amp > 1e-3 * A);
  ASSERT_MSG(e < 1e-10 * amp, "shear wave error %g relative", e / amp);
  for (int d = 0; d < 3; d++) {
    sp__field_free(u[d]);
    sp__field_free(nk[d]);
    sp__field_free(ur[d]);
  }
  sp__field_free(wr);
  sp__field_free(wc);
  fix_free(&x);
  return 0;
}

/* The nonlinear term of u = (sin z, sin x, 0) (solenoidal): (u.grad)u =
 * (0, sin z cos x, 0), itself solenoidal, so N = -P[div uu] is exactly
 * (0, -sin z cos x, 0) -- an analytic check independent of the code. */
SP_TEST(nonlinear_exact) {
  fix x;
  ASSERT(fix_init(&x, 16, 12, 16, 2 * M_PI / 16) == 0);
  const sp_grid *g = &x.g;
  double *ur[3], *wr = sp__field_alloc(g), *out = sp__field_alloc(g);
  sp_cplx *nk[3], *wc = sp__cfield_alloc(g);
  for (int d = 0; d < 3; d++) {
    ur[d] = sp__field_alloc(g);
    nk[d] = sp__cfield_alloc(g);
  }
  for (int i = 0; i < 16; i++)
    for (int j = 0; j < 12; j++)
      for (int k = 0; k < 16; k++) {
        size_t r = sp__ridx(g, i, j, k);
        ur[0][r] = sin(k * g->dx);
        ur[1][r] = sin(i * g->dx);
      }
  sp__fluid_nonlinear(g, x.f, ur, nk, wr, wc);
  double e = 0;
  for (int d = 0; d < 3; d++) {
    sp__fft_c2r(x.f, nk[d], out);
    for (int i = 0; i < 16; i++)
      for (int j = 0; j < 12; j++)
        for (int k = 0; k < 16; k++) {
          const double ex = d == 1 ? -sin(k * g->dx) * cos(i * g->dx) : 0;
          e = fmax(e, fabs(out[sp__ridx(g, i, j, k)] - ex));
        }
  }
  ASSERT_MSG(e < 1e-13, "nonlinear term error %g", e);
  for (int d = 0; d < 3; d++) {
    sp__field_free(ur[d]);
    sp__field_free(nk[d]);
  }
  sp__field_free(wr);
  sp__field_free(out);
  sp__field_free(wc);
  fix_free(&x);
  return 0;
}

/* The fused update of the time loop (products in place, separable viscous
 * factors) equals nonlinear + viscous applied separately, on a random
 * de-aliased solenoidal field. */
SP_TEST(fused_update) {
  fix x;
  ASSERT(fix_init(&x, 16, 12, 10, 1.0) == 0);
  const sp_grid *g = &x.g;
  const double nu = 0.8, dt = 0.07;
  sp_cplx *u[3], *v[3], *nk[3], *w[5];
  double *ur[3], *tab[3], *wr = sp__field_alloc(g);
  sp_cplx *wc = sp__cfield_alloc(g);
  sp_rng rg;
  sp__rng_seed(&rg, 17);
  for (int d = 0; d < 3; d++) {
    u[d] = sp__cfield_alloc(g);
    v[d] = sp__cfield_alloc(g);
    nk[d] = sp__cfield_alloc(g);
    ur[d] = sp__field_alloc(g);
    tab[d] = malloc(sizeof(double) * 16);
    for (size_t q = 0; q < g->nreal; q++)
      wr[q] = sp__rng_uniform(&rg) - 0.5;
    sp__fft_r2c(x.f, wr, u[d]);
  }
  for (int q = 0; q < 5; q++)
    w[q] = sp__cfield_alloc(g);
  sp__fluid_project(g, u, 1, NULL, NULL);
  for (int d = 0; d < 3; d++) {
    memcpy(v[d], u[d], g->ncplx * sizeof(sp_cplx));
    sp__fft_c2r(x.f, u[d], ur[d]);
  }
  sp__fluid_nonlinear(g, x.f, ur, nk, wr, wc);
  ref_viscous(g, u, nk, nu, dt);
  sp__fluid_visc_tables(g, nu, dt, tab);
  sp__fluid_advance(g, x.f, v, ur, w, nu, dt, tab, 1.0);
  double e = 0, m = 0;
  for (int d = 0; d < 3; d++)
    for (size_t q = 0; q < g->ncplx; q++) {
      e = fmax(e, cabs(u[d][q] - v[d][q]));
      m = fmax(m, cabs(u[d][q]));
    }
  ASSERT(m > 1);
  ASSERT_MSG(e <= 1e-13 * m, "fused vs separate: %g of %g", e, m);
  for (int d = 0; d < 3; d++) {
    sp__field_free(u[d]);
    sp__field_free(v[d]);
    sp__field_free(nk[d]);
    sp__field_free(ur[d]);
    free(tab[d]);
  }
  for (int q = 0; q < 5; q++)
    sp__field_free(w[q]);
  sp__field_free(wr);
  sp__field_free(wc);
  fix_free(&x);
  return 0;
}

/* phi in [0, 1], exactly 1 deep inside and 0 outside the support, 1/2 at
 * r = a. */
SP_TEST(profile_range) {
  const double a = 4, xi = 2, dx = 1;
  for (int i = 0; i <= 1000; i++) {
    double r = 8.0 * i / 1000;
    double p = sp__profile(r, a, xi, dx);
    ASSERT(p >= 0 && p <= 1);
    if (r <= a - xi / 2) ASSERT(p == 1.0);
    if (r >= a + xi / 2) ASSERT(p == 0.0);
  }
  ASSERT_NEAR(sp__profile(a, a, xi, dx), 0.5, 1e-15);
  return 0;
}

/* Volume of the profile, 4 pi int r^2 g(r) dr, by Simpson quadrature. */
static double profile_volume_continuum(double a, double xi) {
  const int n = 20000;
  const double h = (a + xi / 2) / n;
  double s = 0;
  for (int i = 0; i <= n; i++) {
    double r = i * h, w = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
    s += w * r * r * sp__profile(r, a, xi, 1.0);
  }
  return 4 * M_PI * s * h / 3;
}

/* The grid integral of phi equals the continuum volume of the profile
 * within 0.2 % at xi = 2 dx and 1 % at xi = 1 dx (a sharper interface is
 * resolved worse), and the nominal sphere volume within 1 % for a >= 4 dx at
 * xi = 1 dx and for a >= 5.5 dx at xi = 2 dx.  (KAPSEL's profile is
 * antisymmetric about r = a, so its volume exceeds (4/3) pi a^3 by
 * 16 pi a int_0^{xi/2} d g(a + d) dd: 1.6 % at a = 4, xi = 2, 1.0 % at a = 5,
 * 0.4 % at xi = 1 -- a property of the profile, not of the grid.) */
SP_TEST(profile_volume) {
  fix x;
  ASSERT(fix_init(&x, 32, 32, 32, 1.0) == 0);
  const double radii[] = {4, 5, 5.5, 6.5, 8};
  const double xis[] = {1, 2};
  for (int ia = 0; ia < 5; ia++)
    for (int ix = 0; ix < 2; ix++) {
      const double a = radii[ia], xi = xis[ix];
      sp_stencil_shape sh;
      sp_error err;
      ASSERT(sp__stencil_shape_init(&sh, a, xi, 1.0, 0.0, &err) == 0);
      sp_stencil_entry *e = malloc(sizeof *e * (size_t)sh.count);
      const double R[3] = {15.3, 16.71, 14.05};
      int n = sp__stencil_build(&x.g, &sh, R, a, xi, e);
      double vol = 0, mom[3] = {0, 0, 0};
      for (int m = 0; m < n; m++) {
        ASSERT(e[m].phi > 0 && e[m].phi <= 1);
        vol += e[m].phi;
        for (int d = 0; d < 3; d++)
          mom[d] += e[m].phi * e[m].r[d];
      }
      const double v0 = 4.0 / 3.0 * M_PI * a * a * a, vc = profile_volume_continuum(a, xi);
      fprintf(stderr, "a=%g xi=%g: grid %.4f continuum %.4f sphere %.4f (%+.3f%% vs sphere)\n", a,
              xi, vol, vc, v0, 100 * (vol - v0) / v0);
      ASSERT_MSG(fabs(vol - vc) < (xi >= 2 ? 0.002 : 0.01) * vc,
                 "a=%g xi=%g: grid %g vs continuum %g", a, xi, vol, vc);
      if ((xi == 1 && a >= 4) || (xi == 2 && a >= 5.5))
        ASSERT_MSG(fabs(vol - v0) < 0.01 * v0, "a=%g xi=%g: int phi = %g vs %g (%.3f%%)", a, xi,
                   vol, v0, 100 * (vol - v0) / v0);
      /* the profile is centred: first moment small compared to a V */
      for (int d = 0; d < 3; d++)
        ASSERT(fabs(mom[d]) < 1e-2 * a * v0);
      free(e);
      sp__stencil_shape_free(&sh);
    }
  fix_free(&x);
  return 0;
}

SP_TEST_MAIN(T(round_trip), T(derivative_sine), T(projection_divergence), T(parseval), T(linearity),
             T(shift_phase), T(shear_wave_decay), T(nonlinear_exact), T(fused_update),
             T(profile_range), T(profile_volume))
