sp_add_tests(EXE test_fft SOURCES test_fft.c LABELS "unit;fft" TIMEOUT 60
  TESTS round_trip derivative_sine projection_divergence parseval linearity shift_phase
        shear_wave_decay nonlinear_exact fused_update profile_range profile_volume)

# Every exported symbol of the engine carries the sp_ prefix (public sp_*,
# declared in include/spflow/; internal sp__*), and an internal one the name
# of its module (symbols.txt): nothing else leaks into programs that link
# it, and a symbol says which file defines it.
add_test(NAME symbols.sp_prefix
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_symbols.sh $<TARGET_FILE:spflow_engine>
          ${CMAKE_CURRENT_SOURCE_DIR}/symbols.txt ${PROJECT_SOURCE_DIR}/include)
set_tests_properties(symbols.sp_prefix PROPERTIES TIMEOUT 30 LABELS "unit")

# The layers (engine/CMakeLists.txt) are enforced by include directories;
# a relative path would walk around them.
add_test(NAME layers.no_relative_includes
  COMMAND sh -c "! grep -rn '#include \"\\.\\./' '${PROJECT_SOURCE_DIR}/engine'")
set_tests_properties(layers.no_relative_includes PROPERTIES TIMEOUT 30 LABELS "unit")
