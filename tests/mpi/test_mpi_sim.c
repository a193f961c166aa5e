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

static const char *const spec_shear =
    "{\"mode\": \"shear\", \"mesh\": {\"n\": [16, 16, 16]}, \"shear\": {\"rate\": 0.01},"
    " \"particles\": {\"radius\": 3, \"xi\": 2, \"species\": [{\"count\": 1}]}, \"steps\": 4}";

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

/* An allocation that fails on one rank only while the simulation is
 * created (every allocation of the last rank in turn): every rank returns
 * the same failure, the others name the failing rank, and nobody waits in
 * a collective the failed rank never reaches (the test's timeout). */
static int create_fail_sweep(const char *doc, const char *what) {
  int rank, size;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  sp_params p;
  sp_spec_errors e = {0};
  ASSERT(sp_spec_parse(doc, strlen(doc), &p, &e) == SP_OK);
  MPI_Comm world = MPI_COMM_WORLD;
  sp_sim_opts o = {.threads = 1, .mpi_comm = &world};
  int failures = 0, done = 0;
  for (long k = 1; k < 100000 && !done; k++) {
    sp_error err = {0};
    if (getenv("SP_DEBUG_SWEEP")) fprintf(stderr, "rank %d k %ld\n", rank, k);
    if (rank == size - 1) sp__alloc_fail_after(k);
    sp_sim *s = sp_sim_create(&p, &o, &err);
    sp__alloc_fail_after(0);
    int ok = s != NULL, named = s != NULL || rank == size - 1 || strstr(err.msg, "rank ") != NULL;
    int v[2] = {ok, named}, mn[2], mx[2];
    MPI_Allreduce(v, mn, 2, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    MPI_Allreduce(v, mx, 2, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    if (s && mn[0]) ASSERT_EQ_INT(sp_sim_step(s, 1), SP_OK); /* the ranks still talk */
    sp_sim_destroy(s);
    ASSERT_EQ_INT(mn[0], mx[0]); /* all created, or none */
    ASSERT_EQ_INT(mn[1], 1);     /* the others say which rank failed */
    if (mn[0])
      done = 1; /* k is past the last allocation of creation */
    else
      failures++;
  }
  sp_params_free(&p);
  if (rank == 0)
    fprintf(stderr, "%s: %d allocations failed in turn on rank %d of %d, every rank agreed\n", what,
            failures, size - 1, size);
  ASSERT(done && failures > 10);
  return 0;
}

SP_TEST(create_fail_one_rank_ns) { return create_fail_sweep(spec_ns, "navier_stokes"); }

SP_TEST(create_fail_one_rank_shear) { return create_fail_sweep(spec_shear, "shear"); }

SP_TEST(create_fail_one_rank_electrolyte) {
  return create_fail_sweep(
      "{\"mode\": \"electrolyte\", \"mesh\": {\"n\": [16, 16, 16]},"
      " \"particles\": {\"radius\": 3, \"xi\": 2, \"species\": [{\"count\": 1, \"charge\": -10}]},"
      " \"electrolyte\": {\"salt\": {\"debye_length\": 4}}, \"steps\": 4}",
      "electrolyte");
}

/* The same for writing and reading a checkpoint (collective files): each
 * allocation of the last rank fails in turn, in sp_sim_save_checkpoint and
 * then in sp_sim_load_checkpoint of a fresh simulation; every rank returns
 * the same outcome and the ranks still talk afterwards. */
static int ckpt_fail_sweep(const char *doc, const char *what, int load) {
  int rank, size;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  char path[256];
  snprintf(path, sizeof path, "%s/mpi_ckfail_%s_np%d.h5", SP_BINARY_DIR, what, size);
  sp_error err = {0};
  sp_sim *s = make(doc, &err);
  ASSERT(s != NULL);
  ASSERT_EQ_INT(sp_sim_step(s, 2), SP_OK);
  ASSERT_EQ_INT(sp_sim_save_checkpoint(s, path), SP_OK);
  int failures = 0, done = 0;
  for (long k = 1; k < 100000 && !done; k++) {
    sp_sim *t = load ? make(doc, &err) : s;
    ASSERT(t != NULL);
    if (rank == size - 1) sp__alloc_fail_after(k);
    const int rc = load ? sp_sim_load_checkpoint(t, path) : sp_sim_save_checkpoint(t, path);
    sp__alloc_fail_after(0);
    int v = rc, mn, mx;
    MPI_Allreduce(&v, &mn, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    MPI_Allreduce(&v, &mx, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    ASSERT_EQ_INT(mn, mx); /* the same outcome on every rank */
    if (rc == SP_OK) {
      ASSERT_EQ_INT(sp_sim_step(t, 1), SP_OK); /* the ranks still talk */
      done = 1;
    } else {
      failures++;
    }
    if (load) sp_sim_destroy(t);
  }
  sp_sim_destroy(s);
  if (rank == 0)
    fprintf(stderr, "%s %s: %d allocations failed in turn on rank %d of %d, every rank agreed\n",
            what, load ? "load" : "save", failures, size - 1, size);
  ASSERT(done && failures >= 2);
  return 0;
}

SP_TEST(checkpoint_fail_one_rank) {
  int rc = ckpt_fail_sweep(spec_ns, "navier_stokes", 0);
  if (!rc) rc = ckpt_fail_sweep(spec_ns, "navier_stokes", 1);
  if (!rc) rc = ckpt_fail_sweep(spec_shear, "shear", 1);
  return rc;
}

/* shear.method lees_edwards is refused on the distributed engine (its
 * remap moves spectral modes between y-slabs), with an error naming the
 * field, on every rank. */
SP_TEST(lees_edwards_refused) {
  static const char *const doc =
      "{\"mode\": \"shear\", \"mesh\": {\"n\": [16, 16, 16]}, \"steps\": 10,"
      " \"shear\": {\"rate\": 0.01, \"method\": \"lees_edwards\"}}";
  sp_error err = {0};
  sp_sim *s = make(doc, &err);
  ASSERT(s == NULL);
  ASSERT_EQ_INT(err.code, SP_EINVAL);
  ASSERT(!strcmp(err.field, "shear.method"));
  ASSERT(strstr(err.msg, "distributed") != NULL);
  return 0;
}

SP_MPI_TEST_MAIN(T(nan_on_one_rank), T(create_fail_one_rank_ns), T(create_fail_one_rank_shear),
                 T(create_fail_one_rank_electrolyte), T(checkpoint_fail_one_rank),
                 T(lees_edwards_refused))
