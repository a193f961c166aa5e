# Job-specification layer (engine/spec, cli/spec_cmds.c):
# strict parsing, per-field and cross-field rules, defaults, derived
# quantities, resolved echo and round trip, JSON Schema, OOM sweep, and the
# `spflow validate` / `spflow schema` commands.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SP_SPEC_CJSON REQUIRED IMPORTED_TARGET libcjson)
sp_add_tests(EXE test_spec SOURCES test_spec.c LABELS "unit;spec" TIMEOUT 60
  LIBS PkgConfig::SP_SPEC_CJSON
  TESTS example_parses defaults_filled params_default wrong_type non_finite integer_rules
        duplicate_key unknown_key out_of_range missing_required bad_enum schema_and_name
        mode_sections output_fields_mode user_particles electrolyte_rules resources_rules impossible_configs
        many_errors malformed_json exact_values resume_rule derived_values round_trip derived_key_ignored schema_valid
        schema_jsonschema validate_struct oom_sweep cli_validate cli_schema)
# The CLI tests run the built program; schema_jsonschema needs python3 jsonschema.
add_dependencies(test_spec spflow)
set_tests_properties(test_spec.schema_jsonschema PROPERTIES SKIP_RETURN_CODE 77)
# engine/spec's layers include downwards only; engine/base includes no module.
add_test(NAME spec.layers COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/layers.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(spec.layers PROPERTIES LABELS "unit;spec" TIMEOUT 30)
