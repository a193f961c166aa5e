sp_add_tests(EXE test_fft SOURCES test_fft.c LABELS "unit;fft" TIMEOUT 60
  TESTS round_trip derivative_sine projection_divergence parseval linearity shift_phase
        shear_wave_decay nonlinear_exact fused_update profile_range profile_volume)

# Every exported symbol of the engine carries the sp_ prefix (public sp_*,
# internal sp__*): nothing else leaks into programs that link it.
add_test(NAME symbols.sp_prefix
  COMMAND sh -c "nm -g --defined-only '$<TARGET_FILE:spflow_engine>' | awk 'NF==3 {print $3}' | grep -v '^sp_' | grep . && exit 1 || exit 0")
set_tests_properties(symbols.sp_prefix PROPERTIES TIMEOUT 30 LABELS "unit")
