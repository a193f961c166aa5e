foreach(t ndjson sigterm invalid mode fields)
  add_test(NAME cli.${t} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.sh $<TARGET_FILE:spflow> ${t})
  set_tests_properties(cli.${t} PROPERTIES TIMEOUT 300 LABELS "unit;cli")
endforeach()
