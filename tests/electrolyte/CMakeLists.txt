# Mode electrolyte against tests/data ("Electrophoresis" in its README).  The fast
# set runs under `ctest -L electrolyte -LE slow`; the long mobility runs
# carry the "slow" label.
sp_add_tests(EXE test_electrolyte SOURCES test_electrolyte.c LABELS "physics;electrolyte"
  TIMEOUT 300
  TESTS dh_equilibrium conservation_moving saltfree_counterions per_particle_charge
        field_reverse_linear ac_field_follows resume_bitwise threads_deterministic mobility_fast
        self_force_fluid_slower)
sp_add_tests(EXE test_electrolyte_slow SOURCES test_electrolyte.c LABELS "physics;electrolyte;slow"
  TIMEOUT 3000
  TESTS mobility_henry_ka1 mobility_henry_ka3 mobility_ow_ka1 kapsel_sample_self_force_particle
        kapsel_sample_self_force_fluid)
