/* Periodic Oseen drag of a simple-cubic array of spheres with the sphere's
 * surface traction solved for (issue 19): the reference of
 * tests/physics/test_inertia.c beyond oseen_lattice.c's uniform traction.
 *
 * One sphere of radius a per periodic cube of side L moves with velocity U
 * (|| x) through fluid at zero mean velocity (FIX_CELL).  A force density f
 * moving rigidly with the sphere has the steady co-moving field
 *   u_k = P_k f_k / (V (eta k^2 - i rho k.U)),   k != 0
 * (lab-frame unsteady Stokes = the Oseen equations in the sphere's frame;
 * oseen_lattice.c).  The sphere is a surface traction f(x) on |x| = a,
 * expanded as f = sum_{d,l,m} c_{dlm} e_d Y_lm(x^) (real spherical
 * harmonics, l <= LMAX), whose transforms are
 *   psi_{dlm}(k) = 4 pi a^2 (-i)^l j_l(k a) Y_lm(k^) e_d.
 * The no-slip condition u = U on the surface is imposed in the Galerkin
 * sense (tested with the same functions):
 *   sum_b M_ab c_b = int_S psi_a . U dS,
 *   M_ab = (1/V) sum_{k != 0} conj(psi_a(k)) . P_k psi_b(k) / (eta k^2 - i rho k.U),
 * and F = sum of the l = 0 coefficients times a^2 sqrt(4 pi).  Stokes (U = 0)
 * with LMAX = 0 is the uniform traction of an isolated sphere, the
 * j0(k a)^2-weighted Hasimoto sum; LMAX >= 1 lets the traction become fore-aft
 * asymmetric, which the Oseen term forces at O(Re): by the reciprocal
 * theorem that lowers the drag at the same order, O(Re^2) in a periodic box,
 * as the retained symmetric part raises it (the antisymmetric part A of M
 * enters as -(A y).S^-1 (A y) <= 0).  The sums converge like 1/K_c
 * (terms ~ k^-4); the ratio K(Re)/K(0) at the same cut-off much faster,
 * and the program prints it at two cut-offs.
 *
 * Build and run:  cc -O2 oseen_galerkin.c -lm && ./a.out > oseen_galerkin.csv
 * (eta = rho = a = 1; about 5 minutes on one core). */
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#define LMAX 3
#define NH ((LMAX + 1) * (LMAX + 1)) /* harmonics per component */
#define NB (3 * NH)                  /* basis functions */

/* spherical Bessel j_0..j_LMAX at x > 0 (upward recursion; x >= 0.1 here,
 * series below it) */
static void sph_bessel(double x, double *j) {
  if (x < 0.1) {
    const double x2 = x * x;
    double p = 1, dfac = 1;
    for (int l = 0; l <= LMAX; l++) {
      dfac *= 2 * l + 1; /* (2l+1)!! */
      j[l] = p / dfac * (1 - x2 / (2 * (2 * l + 3)) + x2 * x2 / (8 * (2 * l + 3) * (2 * l + 5)));
      p *= x;
    }
    return;
  }
  j[0] = sin(x) / x;
  if (LMAX >= 1) j[1] = sin(x) / (x * x) - cos(x) / x;
  for (int l = 1; l < LMAX; l++)
    j[l + 1] = (2 * l + 1) / x * j[l] - j[l - 1];
}

/* real orthonormal spherical harmonics Y_lm(n^), index l^2 + l + m */
static void real_sh(double x, double y, double z, double *Y) {
  const double ct = z, st = sqrt(fmax(0, 1 - z * z)), phi = atan2(y, x);
  /* associated Legendre P_l^m(ct) without the Condon-Shortley phase */
  double P[LMAX + 1][LMAX + 1];
  memset(P, 0, sizeof P);
  P[0][0] = 1;
  for (int m = 1; m <= LMAX; m++)
    P[m][m] = (2 * m - 1) * st * P[m - 1][m - 1];
  for (int m = 0; m < LMAX; m++)
    P[m + 1][m] = (2 * m + 1) * ct * P[m][m];
  for (int m = 0; m <= LMAX; m++)
    for (int l = m + 2; l <= LMAX; l++)
      P[l][m] = ((2 * l - 1) * ct * P[l - 1][m] - (l + m - 1) * P[l - 2][m]) / (l - m);
  for (int l = 0; l <= LMAX; l++)
    for (int m = 0; m <= l; m++) {
      double f = (2 * l + 1) / (4 * M_PI);
      for (int q = l - m + 1; q <= l + m; q++)
        f /= q; /* (l-m)!/(l+m)! */
      const double N = sqrt(f) * P[l][m];
      if (m == 0)
        Y[l * l + l] = N;
      else {
        Y[l * l + l + m] = sqrt(2) * N * cos(m * phi);
        Y[l * l + l - m] = sqrt(2) * N * sin(m * phi);
      }
    }
}

/* Gaussian elimination with partial pivoting, n x n, A destroyed; b -> x */
static int solve(int n, double complex A[NB][NB], double complex *b) {
  for (int c = 0; c < n; c++) {
    int p = c;
    for (int r = c + 1; r < n; r++)
      if (cabs(A[r][c]) > cabs(A[p][c])) p = r;
    if (cabs(A[p][c]) == 0) return 1;
    if (p != c) {
      for (int k = 0; k < n; k++) {
        const double complex t = A[c][k];
        A[c][k] = A[p][k];
        A[p][k] = t;
      }
      const double complex t = b[c];
      b[c] = b[p];
      b[p] = t;
    }
    for (int r = c + 1; r < n; r++) {
      const double complex f = A[r][c] / A[c][c];
      for (int k = c; k < n; k++)
        A[r][k] -= f * A[c][k];
      b[r] -= f * b[c];
    }
  }
  for (int c = n - 1; c >= 0; c--) {
    for (int k = c + 1; k < n; k++)
      b[c] -= A[c][k] * b[k];
    b[c] /= A[c][c];
  }
  return 0;
}

static double complex M[NB][NB];

/* drag K = F / (6 pi eta a U) for box L, speed U (a = eta = rho = 1), the
 * traction up to degree lmax, modes |n| < nc */
static double drag(double L, double U, int lmax, int nc) {
  const int nh = (lmax + 1) * (lmax + 1), nb = 3 * nh;
  const double k0 = 2 * M_PI / L, V = L * L * L;
  memset(M, 0, sizeof M);
  for (int i = -nc; i <= nc; i++)
    for (int j = -nc; j <= nc; j++)
      for (int k = -nc; k <= nc; k++) {
        const int n2 = i * i + j * j + k * k;
        if (n2 == 0 || n2 >= nc * nc) continue;
        const double kv[3] = {k0 * i, k0 * j, k0 * k}, k2 = k0 * k0 * n2, km = sqrt(k2);
        const double complex g = 1.0 / (k2 - I * kv[0] * U);
        double jl[LMAX + 1], Y[NH];
        sph_bessel(km, jl);
        real_sh(kv[0] / km, kv[1] / km, kv[2] / km, Y);
        double complex s[NH];
        for (int l = 0; l <= lmax; l++) {
          const double complex ph = l == 0 ? 1 : l == 1 ? -I : l == 2 ? -1 : I; /* (-i)^l */
          for (int m = -l; m <= l; m++)
            s[l * l + l + m] = 4 * M_PI * ph * jl[l] * Y[l * l + l + m];
        }
        for (int d = 0; d < 3; d++)
          for (int e = 0; e < 3; e++) {
            const double Pde = (d == e) - kv[d] * kv[e] / k2;
            if (Pde == 0) continue;
            const double complex gp = g * Pde / V;
            for (int a = 0; a < nh; a++) {
              const double complex ca = conj(s[a]) * gp;
              for (int b = 0; b < nh; b++)
                M[d * nh + a][e * nh + b] += ca * s[b];
            }
          }
      }
  /* the compact layout of the first nb rows/columns */
  static double complex A[NB][NB];
  double complex rhs[NB];
  for (int r = 0; r < nb; r++) {
    for (int c = 0; c < nb; c++)
      A[r][c] = M[r][c];
    rhs[r] = 0;
  }
  rhs[0 * nh + 0] = U * sqrt(4 * M_PI); /* int_S e_x Y00 . U dS, a = 1 */
  if (solve(nb, A, rhs)) return NAN;
  const double F = creal(rhs[0]) * sqrt(4 * M_PI);
  return F / (6 * M_PI * U);
}

int main(void) {
  const double Lr[] = {8, 12, 16};
  const double Re[] = {0.1, 0.5, 0.94, 0.95, 1.0, 1.5};
  const double Us = 1e-6; /* the Stokes limit */
  printf("# periodic Oseen drag, sphere traction by Galerkin in real spherical harmonics "
         "(tests/data/oseen/oseen_galerkin.c); K = F/(6 pi eta a U), Re = 2 a U / nu; "
         "K_ratio_l0: uniform traction (as oseen_lattice.c K_ratio_sphere); K_ratio: traction up "
         "to l = %d; nc = mode cut-off |n| < nc\n",
         LMAX);
  printf("L_over_a,Re,nc,K0_l0,K0,K_ratio_l0,K_ratio\n");
  for (size_t l = 0; l < sizeof Lr / sizeof *Lr; l++)
    for (int nc = 24; nc <= 48; nc *= 2) {
      const double K00 = drag(Lr[l], Us, 0, nc), K0 = drag(Lr[l], Us, LMAX, nc);
      for (size_t r = 0; r < sizeof Re / sizeof *Re; r++) {
        const double U = Re[r] / 2;
        printf("%g,%g,%d,%.6f,%.6f,%.6f,%.6f\n", Lr[l], Re[r], nc, K00, K0,
               drag(Lr[l], U, 0, nc) / K00, drag(Lr[l], U, LMAX, nc) / K0);
        fflush(stdout);
      }
    }
  return 0;
}
