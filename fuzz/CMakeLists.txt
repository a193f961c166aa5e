# libFuzzer harnesses (clang, -DSP_FUZZ=ON; scripts/fuzz builds and runs them).
add_executable(fuzz_spec fuzz_spec.c)
target_link_libraries(fuzz_spec PRIVATE spflow_engine)
target_link_options(fuzz_spec PRIVATE -fsanitize=fuzzer)

if(TARGET spflowd_core)
  add_executable(fuzz_http fuzz_http.c $<TARGET_OBJECTS:spflowd_core>)
  target_compile_definitions(fuzz_http PRIVATE SP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(fuzz_http PRIVATE spflowd_core)
  target_link_options(fuzz_http PRIVATE -fsanitize=fuzzer)
endif()
