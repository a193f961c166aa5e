/* The distributed simulation object on the ranks of MPI_COMM_WORLD
 * (issue 10, docs/scaling.md): a failure that starts on one rank stops
 * every rank at the same step with the same error, and nothing hangs (the
 * test's timeout). */
#include <math.h>

#include "mpi_test.h"
#include "sim.h"
#include "spflow/sp_spec.h"

static const char *const spec_ns =
    "{\"mode\": \"navier_stokes\", \"mesh\": {\"n\": [16, 16, 16]},"
    " \"particles\": {\"radius\": 3, \"xi\": 2, \"species\": [{\"count\": 2}]},"
    " \"gravity\": {\"g\": 0.01}, \"steps\": 10, \"seed\": 5}";

static sp_sim *make(const char *doc, sp_error *err) {
  sp_params p;
  sp_spec_errors e = {0};
  if (sp_spec_parse(doc, strlen(doc), &p, &e)) {
    sp_spec_errors_free(&e);
    return NULL;
  }
  MPI_Comm world = MPI_COMM_WORLD;
  sp_sim_opts o = {.threads = 1, .mpi_comm = &world};
  sp_sim *s = sp_sim_create(&p, &o, err);
  sp_params_free(&p);
  return s;
}

/* A NaN put into one spectral mode of the last rank holding planes: the
 * next step fails on every rank alike (the NaN reaches every x-slab through
 * the transforms, and the kinetic energy is a sum over all ranks). */
SP_TEST(nan_on_one_rank) {
  sp_error err = {0};
  sp_sim *s = make(spec_ns, &err);
  int ok = s != NULL, rank, size;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  int rc0 = ok ? sp_sim_step(s, 3) : -1;
  int holder = ok && s->fl.g.nyl > 0 ? rank : -1, last;
  MPI_Allreduce(&holder, &last, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  if (ok && rank == last) s->fl.uk[1][s->fl.g.ncplx / 2 + 1] = NAN;
  int rc = ok ? sp_sim_step(s, 5) : -1;
  long long step = ok ? (long long)sp_sim_step_count(s) : -1;
  const int said = ok && strstr(sp_sim_errmsg(s), "kinetic_energy") != NULL;
  if (rank == 0 && ok)
    fprintf(stderr, "rank 0: rc %d at step %lld: %s\n", rc, step, sp_sim_errmsg(s));
  long long v[4] = {rc0, rc, step, said}, mn[4], mx[4];
  MPI_Allreduce(v, mn, 4, MPI_LONG_LONG, MPI_MIN, MPI_COMM_WORLD);
  MPI_Allreduce(v, mx, 4, MPI_LONG_LONG, MPI_MAX, MPI_COMM_WORLD);
  sp_sim_destroy(s);
  ASSERT_EQ_INT((int)mn[0], SP_OK);
  ASSERT_EQ_INT((int)mx[0], SP_OK);
  ASSERT_EQ_INT((int)mn[1], SP_ENUMERIC); /* every rank failed, the same way */
  ASSERT_EQ_INT((int)mx[1], SP_ENUMERIC);
  ASSERT_EQ_INT((int)mn[2], 4); /* at the first step after the NaN */
  ASSERT_EQ_INT((int)mx[2], 4);
  ASSERT_EQ_INT((int)mn[3], 1);
  return 0;
}

SP_MPI_TEST_MAIN(T(nan_on_one_rank))
