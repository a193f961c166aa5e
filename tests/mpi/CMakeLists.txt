# The MPI engine (issue 10): programs run under mpirun on 1-4 ranks
# (label `mpi`).  More ranks than the 2 cores of a CI machine need
# --oversubscribe (Open MPI); CI runs as root, so the two
# OMPI_ALLOW_RUN_AS_ROOT* variables are set for these tests only, never for
# users.  Built only with SP_MPI=ON.
if(NOT SP_MPI)
  return()
endif()

set(SP_MPIEXEC ${MPIEXEC_EXECUTABLE})
set(SP_MPIEXEC_FLAGS ${MPIEXEC_PREFLAGS})
execute_process(COMMAND ${SP_MPIEXEC} --version OUTPUT_VARIABLE SP_MPIEXEC_VERSION ERROR_QUIET)
if(SP_MPIEXEC_VERSION MATCHES "Open MPI|OpenRTE")
  list(APPEND SP_MPIEXEC_FLAGS --oversubscribe)
endif()
set(SP_MPI_TEST_ENV "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1;OMP_WAIT_POLICY=PASSIVE")

# sp_add_mpi_test(EXE name TEST t RANKS 1 2 3 [TIMEOUT s] [LABELS ...]):
# registers "<exe>.<t>.np<R>" = mpirun -np R <exe> <t> for each R.
function(sp_add_mpi_test)
  cmake_parse_arguments(A "" "EXE;TEST;TIMEOUT" "RANKS;LABELS" ${ARGN})
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 120)
  endif()
  foreach(r ${A_RANKS})
    add_test(NAME ${A_EXE}.${A_TEST}.np${r}
      COMMAND ${SP_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG} ${r} ${SP_MPIEXEC_FLAGS}
              $<TARGET_FILE:${A_EXE}> ${A_TEST})
    set_tests_properties(${A_EXE}.${A_TEST}.np${r} PROPERTIES TIMEOUT ${A_TIMEOUT}
      LABELS "mpi;${A_LABELS}" ENVIRONMENT "${SP_MPI_TEST_ENV}" PROCESSORS ${r})
  endforeach()
endfunction()

foreach(exe test_mpi_fft test_mpi_ckpt)
  add_executable(${exe} ${exe}.c)
  target_include_directories(${exe} PRIVATE ${PROJECT_SOURCE_DIR}/tests ${SP_ENGINE_INTERNAL_INCLUDES})
  target_link_libraries(${exe} PRIVATE spflow_engine MPI::MPI_C)
  target_compile_definitions(${exe} PRIVATE SP_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}")
endforeach()
foreach(t fft_32 fft_48 fft_100 comm_gather)
  sp_add_mpi_test(EXE test_mpi_fft TEST ${t} RANKS 1 2 3 4)
endforeach()
sp_add_mpi_test(EXE test_mpi_fft TEST fft_zero_planes RANKS 3)
sp_add_mpi_test(EXE test_mpi_fft TEST measure_is_estimate RANKS 1 2)
sp_add_mpi_test(EXE test_mpi_fft TEST too_many_ranks RANKS 3)
sp_add_mpi_test(EXE test_mpi_ckpt TEST restart_across_ranks RANKS 1 2 3 4)
sp_add_mpi_test(EXE test_mpi_ckpt TEST read_errors_agree RANKS 3)
