# Extra linking of the spflow command line: the thin daemon client
# (client.c: spflow submit|status|watch|fetch) uses libcurl, cJSON and
# libcrypto (sha256 of downloads).  Included from the top-level CMakeLists.
pkg_check_modules(CURL REQUIRED IMPORTED_TARGET libcurl)
pkg_check_modules(SP_CLI_CRYPTO REQUIRED IMPORTED_TARGET libcrypto)
target_link_libraries(spflow PRIVATE PkgConfig::CURL PkgConfig::SP_CLI_CRYPTO PkgConfig::CJSON)
