/* Benchmark of the distributed transform pair under mpirun (issue 10).
 *
 *   mpirun -np P bench_fft_mpi [n] [pairs] [threads]
 *
 * One n^3 grid spread over the P ranks (x-slabs real, transposed y-slabs
 * spectral, engine/fft.c); times r2c + c2r pairs (the fastest of 5
 * rounds, every rank timed, the slowest rank reported) and prints the
 * memory per rank: one field's allocation (FFTW-MPI's local size, the
 * largest rank), and the peak resident size of the largest rank.  The
 * time step itself is not distributed yet, so this is the part of a step
 * that is: a navier_stokes step costs about 14 transforms (7 pairs).
 */
#include <math.h>
#include <mpi.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench_util.h"
#include "sp_core.h"

int main(int argc, char **argv) {
  int provided, rank, size;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const int n = argc > 1 ? atoi(argv[1]) : 64, pairs = argc > 2 ? atoi(argv[2]) : 10,
            threads = argc > 3 ? atoi(argv[3]) : 1;
  MPI_Comm world = MPI_COMM_WORLD;
  sp_error err;
  sp_comm *c = sp__comm_create(&world, &err);
  sp_grid g;
  const int nn[3] = {n, n, n};
  if (!c || sp__grid_init_comm(&g, nn, 1.0, c, &err)) {
    if (rank == 0) fprintf(stderr, "bench_fft_mpi: %s\n", err.msg);
    MPI_Finalize();
    return 1;
  }
  sp_fft *f = sp__fft_create(&g, threads, &err);
  double *a = sp__field_alloc(&g), *b = sp__field_alloc(&g);
  sp_cplx *s = sp__cfield_alloc(&g);
  if (!f || !a || !b || !s) {
    fprintf(stderr, "bench_fft_mpi: %s\n", f ? "out of memory" : err.msg);
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  for (size_t i = 0; i < g.nreal; i++)
    a[i] = (double)(i % 17) * 0.1;
  sp__fft_r2c(f, a, s);
  sp__fft_c2r(f, s, b);
  double best = 1e300;
  for (int r = 0; r < 5; r++) {
    MPI_Barrier(MPI_COMM_WORLD);
    double t0 = MPI_Wtime();
    for (int i = 0; i < pairs; i++) {
      sp__fft_r2c(f, a, s);
      sp__fft_c2r(f, s, b);
    }
    double t = (MPI_Wtime() - t0) / pairs;
    MPI_Allreduce(MPI_IN_PLACE, &t, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    best = fmin(best, t);
  }
  long alloc = (long)g.alloc_cplx, hwm = bench_rss_kb("VmHWM:");
  MPI_Allreduce(MPI_IN_PLACE, &alloc, 1, MPI_LONG, MPI_MAX, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &hwm, 1, MPI_LONG, MPI_MAX, MPI_COMM_WORLD);
  if (rank == 0)
    printf("fft %d^3 ranks=%d threads=%d  r2c+c2r pair %.3f ms  field %.2f MiB/rank "
           "(%.1f%% of the grid)  peak RSS %.1f MiB/rank\n",
           n, size, threads, 1e3 * best, alloc * 16.0 / 1048576.0,
           100.0 * alloc / ((double)n * n * (n / 2 + 1)), hwm / 1024.0);
  sp__field_free(a);
  sp__field_free(b);
  sp__field_free(s);
  sp__fft_destroy(f);
  sp__grid_free(&g);
  sp__comm_destroy(c);
  MPI_Finalize();
  return 0;
}
