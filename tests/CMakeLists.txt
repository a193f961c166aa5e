# Test helpers.  Each test area lives in its own subdirectory with its own
# CMakeLists.txt; every test is one ctest entry with a TIMEOUT and LABELS.
#
#   sp_add_tests(EXE name SOURCES a.c b.c LABELS unit TIMEOUT 60 TESTS t1 t2 ...)
# builds one executable and registers "<exe>.<t>" for each t, run as
# `<exe> <t>` (see sp_test.h).
function(sp_add_tests)
  cmake_parse_arguments(A "" "EXE;TIMEOUT" "SOURCES;LABELS;TESTS;LIBS" ${ARGN})
  add_executable(${A_EXE} ${A_SOURCES})
  target_include_directories(${A_EXE} PRIVATE ${PROJECT_SOURCE_DIR}/tests ${SP_ENGINE_INTERNAL_INCLUDES})
  target_link_libraries(${A_EXE} PRIVATE spflow_engine ${A_LIBS})
  target_compile_definitions(${A_EXE} PRIVATE
    SP_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
    SP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SP_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 60)
  endif()
  foreach(t ${A_TESTS})
    add_test(NAME ${A_EXE}.${t} COMMAND ${A_EXE} ${t})
    set_tests_properties(${A_EXE}.${t} PROPERTIES TIMEOUT ${A_TIMEOUT} LABELS "${A_LABELS}")
  endforeach()
endfunction()

file(GLOB SP_TEST_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(d ${SP_TEST_DIRS})
  if(IS_DIRECTORY ${d} AND EXISTS ${d}/CMakeLists.txt)
    add_subdirectory(${d})
  endif()
endforeach()
