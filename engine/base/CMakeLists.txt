# engine/base: allocation, errors, random numbers, atomic file writes -- the
# lowest layer of the engine.  It sees only the public headers.
add_library(spflow_base OBJECT base.c)
target_include_directories(spflow_base PRIVATE ${PROJECT_SOURCE_DIR}/include
  ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(spflow_base PRIVATE SP_BUILDING_LIBRARY)
set_target_properties(spflow_base PROPERTIES POSITION_INDEPENDENT_CODE ON)
