sp_add_tests(EXE test_fft SOURCES test_fft.c LABELS "unit;fft" TIMEOUT 60
  TESTS round_trip derivative_sine projection_divergence parseval linearity shift_phase
        shear_wave_decay profile_range profile_volume)
