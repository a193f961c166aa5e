/* main() of the MPI test programs: MPI_Init_thread (FUNNELED, as spflow
 * run), the test named by argv[1] on every rank, and one verdict: the
 * worst return over the ranks, so every rank exits with the same status.
 * Tests reduce their checks over the ranks before asserting, so a failing
 * rank never leaves the others waiting in a collective. */
#ifndef SPFLOW_MPI_TEST_H
#define SPFLOW_MPI_TEST_H

#include <mpi.h>

#include "sp_test.h"

#define SP_MPI_TEST_MAIN(...)                                                                      \
  int main(int argc, char **argv) {                                                                \
    static const sp_test_entry tests_[] = {__VA_ARGS__};                                           \
    int provided_;                                                                                 \
    MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided_);                                \
    int rc_ = 2;                                                                                   \
    for (size_t i_ = 0; i_ < sizeof tests_ / sizeof tests_[0]; i_++)                               \
      if (argc > 1 && !strcmp(argv[1], tests_[i_].name)) rc_ = tests_[i_].fn();                    \
    int any_ = 0, rank_ = 0;                                                                       \
    MPI_Allreduce(&rc_, &any_, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);                               \
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);                                                         \
    if (rank_ == 0) fprintf(stderr, "%s %s\n", any_ ? "FAIL" : "ok  ", argc > 1 ? argv[1] : "");   \
    MPI_Finalize();                                                                                \
    return any_;                                                                                   \
  }

#endif
