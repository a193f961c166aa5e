add_executable(bench_step bench_step.c)
target_include_directories(bench_step PRIVATE ${SP_ENGINE_INTERNAL_INCLUDES})
target_link_libraries(bench_step PRIVATE spflow_engine)
