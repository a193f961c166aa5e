# spflowd: the job daemon (libmicrohttpd + cJSON + SQLite + libcrypto + HDF5).
pkg_check_modules(MHD REQUIRED IMPORTED_TARGET libmicrohttpd)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(LIBCRYPTO REQUIRED IMPORTED_TARGET libcrypto)
find_package(Threads REQUIRED)

# The OpenAPI document, embedded at build time (served at /api/v1/openapi.json).
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/openapi_json.c
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/openapi.json
    -DOUT=${CMAKE_CURRENT_BINARY_DIR}/openapi_json.c -DNAME=srv_openapi_json
    -P ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/openapi.json ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  COMMENT "Embedding server/openapi.json")

# everything but main.c, shared by the daemon and the HTTP fuzz harness
add_library(spflowd_core OBJECT
  http.c routes_jobs.c routes_files.c routes_misc.c routes_openapi.c routes_archive.c
  store.c jobqueue.c backend_local.c backend_slurm.c events.c conn.c slice.c jsonutil.c ${CMAKE_CURRENT_BINARY_DIR}/openapi_json.c)
target_include_directories(spflowd_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
target_compile_definitions(spflowd_core PRIVATE ${HDF5_C_DEFINITIONS} ${HDF5_DEFINITIONS})
target_link_libraries(spflowd_core PUBLIC spflow_engine PkgConfig::MHD PkgConfig::CJSON
  PkgConfig::SQLITE3 PkgConfig::LIBCRYPTO ${HDF5_C_LIBRARIES} ${HDF5_LIBRARIES}
  Threads::Threads m)

add_executable(spflowd main.c)
target_compile_definitions(spflowd PRIVATE SP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(spflowd PRIVATE spflowd_core)
# the engine next to the daemon is the default --engine
add_dependencies(spflowd spflow)
install(TARGETS spflowd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
