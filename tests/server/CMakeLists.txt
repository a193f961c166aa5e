# spflowd tests: a python3 driver (stdlib only) starts the daemon on
# 127.0.0.1 port 0 with a temporary data dir for each test.  Most tests use
# the fake engine (fake_engine.py, the NDJSON contract of `spflow run`);
# real_engine runs the real `spflow`.
find_package(Python3 COMPONENTS Interpreter)
if(NOT Python3_FOUND OR NOT TARGET spflowd)
  return()
endif()

add_executable(spflowd_mkh5 mkh5.c)
target_include_directories(spflowd_mkh5 PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
target_compile_definitions(spflowd_mkh5 PRIVATE ${HDF5_C_DEFINITIONS} ${HDF5_DEFINITIONS})
target_link_libraries(spflowd_mkh5 PRIVATE ${HDF5_C_LIBRARIES} ${HDF5_LIBRARIES})

set(SP_SERVER_TESTS basic errors session cancel resume sse kill9 crash quota traversal
    concurrent slice shutdown queue_limits examples limits fuzz client real_engine
    slow_clients slow_budget streams load session_revoke csrf dup_headers rank_memory)
foreach(t ${SP_SERVER_TESTS})
  add_test(NAME server.${t}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_server.py ${t})
  set(timeout 90)
  if(t STREQUAL "concurrent" OR t STREQUAL "real_engine")
    set(timeout 180)
  endif()
  set_tests_properties(server.${t} PROPERTIES TIMEOUT ${timeout} LABELS server
    SKIP_RETURN_CODE 77
    ENVIRONMENT "SPFLOWD=$<TARGET_FILE:spflowd>;SPFLOW=$<TARGET_FILE:spflow>;FAKE_ENGINE=${CMAKE_CURRENT_SOURCE_DIR}/fake_engine.py;MKH5=$<TARGET_FILE:spflowd_mkh5>")
endforeach()

# issue 13 (hostile and heavy use): one test per case that broke the daemon
set(SP_HOSTILE_TESTS disk_full observables_dup observables_symlink quota_hard malformed_json
    steps_limit no_paths etag data_dir)
foreach(t ${SP_HOSTILE_TESTS})
  add_test(NAME server.${t}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_hostile.py ${t})
  set_tests_properties(server.${t} PROPERTIES TIMEOUT 90 LABELS server SKIP_RETURN_CODE 77
    ENVIRONMENT "SPFLOWD=$<TARGET_FILE:spflowd>;SPFLOW=$<TARGET_FILE:spflow>;FAKE_ENGINE=${CMAKE_CURRENT_SOURCE_DIR}/fake_engine.py;MKH5=$<TARGET_FILE:spflowd_mkh5>")
endforeach()

# Fuzzing (30 s per harness) and the ThreadSanitizer run of the threaded
# daemon tests: scripts/fuzz builds its own clang trees under this build dir.
find_program(SP_CLANG NAMES clang clang-14)
if(SP_CLANG)
  add_test(NAME fuzz.ci COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz ci)
  set_tests_properties(fuzz.ci PROPERTIES TIMEOUT 1800 LABELS fuzz
    ENVIRONMENT "CC=${SP_CLANG};SP_FUZZ_BUILD=${CMAKE_BINARY_DIR}/fuzz")
  add_test(NAME server.tsan COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz tsan)
  set_tests_properties(server.tsan PROPERTIES TIMEOUT 1800 LABELS "server;tsan"
    ENVIRONMENT "CC=${SP_CLANG};SP_TSAN_BUILD=${CMAKE_BINARY_DIR}/tsan")
endif()
