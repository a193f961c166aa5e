# engine/spec: the job document -- table, strict scan and parser, struct
# operations, checks, derived quantities, resolved echo and schema.
# Its include path holds only the public headers, engine/base and
# engine/spec, so including a simulation header here does not compile;
# tests/spec/layers.sh checks the order of the layers inside (table.h).
add_library(spflow_spec OBJECT
  field.c table.c ctx.c params.c derived.c rules.c check.c scan.c parse.c json.c)
target_include_directories(spflow_spec PRIVATE ${PROJECT_SOURCE_DIR}/include
  ${PROJECT_SOURCE_DIR}/engine/base ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(spflow_spec PRIVATE SP_BUILDING_LIBRARY)
target_link_libraries(spflow_spec PRIVATE PkgConfig::CJSON)
set_target_properties(spflow_spec PROPERTIES POSITION_INDEPENDENT_CODE ON)
