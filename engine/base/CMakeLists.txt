# engine/base: allocation, errors, random numbers, atomic file writes, the
# simulation's communicator (comm.c: the only MPI calls besides the FFT
# plans in core/fft.c and the collective HDF5 files in io/) -- the lowest
# layer of the engine.  It sees only the public headers.
add_library(spflow_base OBJECT base.c comm.c)
target_include_directories(spflow_base PRIVATE ${PROJECT_SOURCE_DIR}/include
  ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(spflow_base PRIVATE SP_BUILDING_LIBRARY)
set_target_properties(spflow_base PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(SP_MPI)
  target_compile_definitions(spflow_base PRIVATE SP_HAVE_MPI=1)
  target_link_libraries(spflow_base PRIVATE MPI::MPI_C)
endif()
