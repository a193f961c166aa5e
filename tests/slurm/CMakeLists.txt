# spflowd's execution backends (issue 11) with the real engine: the slurm
# backend against a one-node Slurm cluster that cluster.py starts as root from
# its own temporary configuration (label `slurm`, one at a time: they share
# the machine's cores), and the local backend's resources and mpirun path
# (label `server`).  Without slurm-wlm/munge or root the slurm ones skip (77).
find_package(Python3 COMPONENTS Interpreter)
if(NOT Python3_FOUND OR NOT TARGET spflowd)
  return()
endif()
set(SP_SLURM_ENV "SPFLOWD=$<TARGET_FILE:spflowd>;SPFLOW=$<TARGET_FILE:spflow>;FAKE_ENGINE=${PROJECT_SOURCE_DIR}/tests/server/fake_engine.py")
foreach(t submit cancel walltime kill9 ranks2 local_ranks2 local_resources)
  add_test(NAME slurm.${t}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_slurm.py ${t})
  set(timeout 240)
  set(labels slurm)
  if(t STREQUAL "walltime")
    set(timeout 480)
  endif()
  if(t MATCHES "^local_")
    set(labels server)
    set(timeout 120)
  endif()
  set_tests_properties(slurm.${t} PROPERTIES TIMEOUT ${timeout} LABELS "${labels}"
    SKIP_RETURN_CODE 77 RESOURCE_LOCK slurm_cluster ENVIRONMENT "${SP_SLURM_ENV}")
endforeach()
