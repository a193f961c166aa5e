# Web page tests (issue 6).  node is part of the toolchain: no node, no configure.
#
#   web.unit  node --test web/test/      pure ES modules: SSE parsing and dispatch,
#                                        colour map, JSON pointer -> text position,
#                                        progress/ETA formatting, slices, plots, API client,
#                                        vendored uPlot == lockfile version
#   web.deps  web/scripts/ensure-deps.mjs  `npm ci` in web/ when node_modules is missing
#                                        or differs from package-lock.json (fixture)
#   web.e2e   node web/e2e/e2e.mjs       headless Debian chromium + playwright-core
#                                        against the real bin/spflowd on a random port;
#                                        screenshots in ${CMAKE_BINARY_DIR}/artifacts/web
find_program(SP_NODE node REQUIRED)

set(SP_WEB_DIR ${PROJECT_SOURCE_DIR}/web)

add_test(NAME web.unit
  COMMAND ${SP_NODE} --test ${SP_WEB_DIR}/test/
  WORKING_DIRECTORY ${SP_WEB_DIR})
set_tests_properties(web.unit PROPERTIES TIMEOUT 60 LABELS "web")

# web/node_modules as pinned by the lockfile (npm ci only if missing or stale).
add_test(NAME web.deps
  COMMAND ${SP_NODE} ${SP_WEB_DIR}/scripts/ensure-deps.mjs
  WORKING_DIRECTORY ${SP_WEB_DIR})
set_tests_properties(web.deps PROPERTIES TIMEOUT 300 LABELS "web" FIXTURES_SETUP web_deps)

set(SP_WEB_ARTIFACTS ${CMAKE_BINARY_DIR}/artifacts/web)
add_test(NAME web.e2e
  COMMAND ${CMAKE_COMMAND} -E env
    SPFLOWD=${PROJECT_BINARY_DIR}/bin/spflowd
    "SPFLOWD_ARGS=--engine ${PROJECT_BINARY_DIR}/bin/spflow --web ${SP_WEB_DIR} --examples ${PROJECT_SOURCE_DIR}/examples"
    SPFLOW_E2E_ARTIFACTS=${SP_WEB_ARTIFACTS}
    CHROMIUM=/usr/bin/chromium
    ${SP_NODE} ${SP_WEB_DIR}/e2e/e2e.mjs
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(web.e2e PROPERTIES TIMEOUT 600 LABELS "web;e2e" FIXTURES_REQUIRED web_deps)
