/* Periodic Oseen drag of a simple-cubic array of spheres (one sphere of
 * radius a per cube of side L), to leading order in the Reynolds number:
 * the reference of tests/physics/test_inertia.c (issue 19).
 *
 * A point force F moving with velocity U through the periodic box, fluid
 * at zero mean velocity (FIX_CELL), lab-frame unsteady Stokes
 *   rho du/dt = -grad p + eta lap u + F sum_n delta(x - U t - n L),
 * has the steady co-moving solution u_k = P_k F / (V (eta k^2 - i rho k.U)),
 * so the velocity it induces at its own position (the k and -k terms
 * summed) is  (1/V) sum_{k != 0} P_k F eta k^2 / (eta^2 k^4 + rho^2 (k.U)^2)
 * (the Oseen propagator; it is the exact O(Re) term of full Navier-Stokes,
 * too, as the Oseen linearisation is).  Its Stokes part (U = 0) is
 * Hasimoto's periodic correction, which the sphere's finite size
 * regularises; the difference from it converges (terms ~ k^-4):
 *   Delta = -(1/V) sum_{k != 0} (1 - kx^2/k^2) rho^2 kx^2 U^2
 *                  / (eta k^2 (eta^2 k^4 + rho^2 kx^2 U^2)),    U || x,
 * summed over |k| < K_c plus the tail rho^2 U^2 / (15 pi^2 eta^3 K_c)
 * (the integrand's large-k form, angular factor 8 pi/15).  The sphere's
 * mobility is mu = mu_0 + Delta with mu_0 = 1 / (6 pi eta a K_0(phi)),
 * K_0 the Stokes drag of the array (Hasimoto 1959 with the Sangani &
 * Acrivos 1982 terms), so  K(Re)/K(0) = mu_0 / (mu_0 + Delta),
 * Re = 2 a U rho / eta.
 * The point force is the sphere only where k a << 1.  In boxes of
 * L = 12-16 a at Re ~ 1 the Oseen length nu/U is about L/2, so the sum is
 * carried by the lowest lattice modes, k a = 0.5-1.5, where the sphere's
 * form factor matters: a translating sphere's surface traction is uniform
 * (Stokes), its Fourier transform is F j0(k a), and its velocity is the
 * surface average of the field, another j0(k a).  The column K_ratio_sphere
 * weighs each mode with j0(k a)^2 (the leading finite-size correction; the
 * O(Re) non-uniformity of the traction is neglected; oseen_galerkin.c
 * solves for it: it lowers the increase by a quarter at L/a = 12, Re = 1).  Check: as L -> infinity
 * the sum becomes the integral, Delta -> -rho U/(16 pi eta^2), the Oseen (1910) drag 1 + 3 Re/16;
 * the program prints that approach on stderr.  Build and run:  cc -O2 oseen_lattice.c -lm &&
 * ./a.out > oseen_lattice.csv */
#include <math.h>
#include <stdio.h>

static double K0(double a_over_L) {
  const double c = 4.0 / 3.0 * M_PI * pow(a_over_L, 3);
  return 1.0 / (1 - 1.7601 * cbrt(c) + c - 1.5593 * c * c + 3.9799 * pow(c, 8.0 / 3) -
                3.0734 * pow(c, 10.0 / 3));
}

/* Delta for eta = rho = a = 1, box L, speed U, spherical cutoff |n| < nc;
 * sphere = 1 weighs each mode with j0(k a)^2 (no tail then: it decays
 * like k^-6) */
static double delta(double L, double U, int nc, int sphere) {
  const double k0 = 2 * M_PI / L, U2 = U * U;
  double s = 0;
  for (int i = -nc; i <= nc; i++)
    for (int j = -nc; j <= nc; j++)
      for (int k = -nc; k <= nc; k++) {
        const int n2 = i * i + j * j + k * k;
        if (n2 == 0 || n2 >= nc * nc) continue;
        const double kx = k0 * i, k2 = k0 * k0 * n2, kx2 = kx * kx;
        const double ka = sqrt(k2), j0 = sin(ka) / ka;
        s += (sphere ? j0 * j0 : 1) * (1 - kx2 / k2) * kx2 * U2 / (k2 * (k2 * k2 + kx2 * U2));
      }
  return -s / (L * L * L) - (sphere ? 0 : U2 / (15 * M_PI * M_PI * k0 * nc));
}

int main(void) {
  const double Lr[] = {8, 12, 16};
  const double Re[] = {0.05, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0, 1.1, 1.25, 1.5, 2.0};
  printf(
      "# periodic Oseen lattice sum (tests/data/oseen/oseen_lattice.c): drag ratio K(Re)/K(0) of "
      "one sphere per periodic cube, Re = 2 a U / nu, leading order in Re\n");
  printf("L_over_a,Re,K0,K_ratio,K_ratio_sphere\n");
  for (size_t l = 0; l < sizeof Lr / sizeof *Lr; l++)
    for (size_t r = 0; r < sizeof Re / sizeof *Re; r++) {
      const double a = 1, U = Re[r] / 2, L = Lr[l] * a;
      const double k0 = K0(a / L), mu0 = 1 / (6 * M_PI * k0);
      const double d = delta(L, U, 160, 0), ds = delta(L, U, 160, 1);
      printf("%g,%g,%.6f,%.6f,%.6f\n", Lr[l], Re[r], k0, mu0 / (mu0 + d), mu0 / (mu0 + ds));
    }
  /* check: as L grows the sum tends to the unbounded Oseen integral,
   * Delta -> -rho U / (16 pi eta^2), i.e. 1 + 3 Re/16; slowly, since the
   * images sit in each other's wakes (width ~ sqrt(nu L / U)) */
  for (double L = 50; L <= 400; L *= 2)
    fprintf(stderr, "check: Re = 1, L/a = %g: Delta 16 pi eta^2/(rho U) = %.4f (-> -1)\n", L,
            delta(L, 0.5, 160, 0) * 16 * M_PI / 0.5);
  return 0;
}
