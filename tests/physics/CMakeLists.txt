# Physics tests against the tables in tests/data; the "slow" ones are left out of
# CI's fast set (ctest -LE slow) and run with `ctest -L slow`.
sp_add_tests(EXE test_stokes SOURCES test_stokes.c LABELS "physics" TIMEOUT 900
  TESTS drag_phi_0085 drag_phi_0019 drag_phi_0005 torque_phi_0085 torque_phi_0019
        torque_a4_phi_0098)
sp_add_tests(EXE test_stokes_slow SOURCES test_stokes.c LABELS "physics;slow" TIMEOUT 3000
  TESTS drag_a4_phi_0049)
sp_add_tests(EXE test_sim SOURCES test_sim.c LABELS "physics;unit" TIMEOUT 300
  TESTS momentum_conservation resume_bitwise resume_measured_plans two_sims_deterministic threads_deterministic blowup_reported
        refuses_unknown_mode)
