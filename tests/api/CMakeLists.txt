# The OpenAPI document (server/openapi.json) against the daemon, and the
# Python client (python/spflow_client.py) against the daemon.
find_package(Python3 COMPONENTS Interpreter)
if(NOT Python3_FOUND OR NOT TARGET spflowd)
  return()
endif()
set(SP_API_ENV "SPFLOWD=$<TARGET_FILE:spflowd>;SPFLOW=$<TARGET_FILE:spflow>;FAKE_ENGINE=${PROJECT_SOURCE_DIR}/tests/server/fake_engine.py;MKH5=$<TARGET_FILE:spflowd_mkh5>")
foreach(t routes responses)
  add_test(NAME api.openapi_${t}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_openapi.py ${t})
  set_tests_properties(api.openapi_${t} PROPERTIES TIMEOUT 120 LABELS "server;api"
    ENVIRONMENT "${SP_API_ENV}")
endforeach()
foreach(t install workflow real)
  add_test(NAME api.python_client_${t}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_client_py.py ${t})
  set_tests_properties(api.python_client_${t} PROPERTIES TIMEOUT 180 LABELS "server;api"
    SKIP_RETURN_CODE 77 ENVIRONMENT "${SP_API_ENV}")
endforeach()

# The document itself, by @redocly/cli (npm, pinned; needs Node like tests/web).
find_program(SP_NPM npm)
if(SP_NPM)
  add_test(NAME api.openapi_lint
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lint.sh $<TARGET_FILE:spflow> ${CMAKE_BINARY_DIR})
  set_tests_properties(api.openapi_lint PROPERTIES TIMEOUT 300 LABELS "api")
endif()

foreach(t archive fetch_all snapshots)
  add_test(NAME api.archive_${t}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_archive.py ${t})
  set_tests_properties(api.archive_${t} PROPERTIES TIMEOUT 120 LABELS "server;api"
    ENVIRONMENT "${SP_API_ENV}")
endforeach()
