# The bitwise net (issue 9): small runs of every mode whose observables and
# checkpoint/result digests must stay byte-identical to references produced
# before a refactoring (tests/data/bitwise/).  A change of results on
# purpose regenerates them: `run_case.sh ... --update`, with the numbers
# before and after in the commit message.
add_executable(h5digest h5digest.c)
target_include_directories(h5digest PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
target_compile_definitions(h5digest PRIVATE ${HDF5_C_DEFINITIONS} ${HDF5_DEFINITIONS})
target_link_libraries(h5digest PRIVATE ${HDF5_C_LIBRARIES} ${HDF5_LIBRARIES})
foreach(c ns:20 stokes:15 shear:20 elec:10)
  string(REPLACE ":" ";" cs ${c})
  list(GET cs 0 name)
  list(GET cs 1 split)
  add_test(NAME bitwise.${name}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_case.sh $<TARGET_FILE:spflow> $<TARGET_FILE:h5digest>
            ${PROJECT_SOURCE_DIR}/tests/data/bitwise/${name} ${CMAKE_CURRENT_BINARY_DIR}/${name} ${split})
  set_tests_properties(bitwise.${name} PROPERTIES TIMEOUT 300 LABELS "unit;bitwise")
endforeach()
