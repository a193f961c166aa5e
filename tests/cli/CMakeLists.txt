foreach(t ndjson progress_file sigterm invalid mode fields refuse threads help nonode udf summary h5
        trajectory)
  add_test(NAME cli.${t} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.sh $<TARGET_FILE:spflow> ${t})
  set_tests_properties(cli.${t} PROPERTIES TIMEOUT 300 LABELS "unit;cli")
endforeach()

# The client commands against a real spflowd with the fake engine.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND AND TARGET spflowd)
  foreach(t datadir prefix watchbar)
    add_test(NAME cli.client_${t}
      COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_client.py ${t})
    set_tests_properties(cli.client_${t} PROPERTIES TIMEOUT 120 LABELS "cli;server"
      ENVIRONMENT "SPFLOWD=$<TARGET_FILE:spflowd>;SPFLOW=$<TARGET_FILE:spflow>;FAKE_ENGINE=${PROJECT_SOURCE_DIR}/tests/server/fake_engine.py")
  endforeach()
endif()
