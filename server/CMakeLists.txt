# spflowd: the job daemon (libmicrohttpd + cJSON + SQLite + libcrypto + HDF5).
pkg_check_modules(MHD REQUIRED IMPORTED_TARGET libmicrohttpd)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(LIBCRYPTO REQUIRED IMPORTED_TARGET libcrypto)
find_package(Threads REQUIRED)

add_executable(spflowd
  main.c http.c routes_jobs.c routes_files.c routes_misc.c
  store.c jobqueue.c events.c conn.c slice.c jsonutil.c)
target_include_directories(spflowd PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
  ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
target_compile_definitions(spflowd PRIVATE SP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  ${HDF5_C_DEFINITIONS} ${HDF5_DEFINITIONS})
target_link_libraries(spflowd PRIVATE spflow_engine PkgConfig::MHD PkgConfig::CJSON
  PkgConfig::SQLITE3 PkgConfig::LIBCRYPTO ${HDF5_C_LIBRARIES} ${HDF5_LIBRARIES}
  Threads::Threads m)
# the engine next to the daemon is the default --engine
add_dependencies(spflowd spflow)
install(TARGETS spflowd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
