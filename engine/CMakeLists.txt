# The engine library, one object library per layer.  Each layer sees only
# the include directories of the layers below it (PRIVATE), so including a
# header of a higher layer is a compile error:
#
#   base      (engine/base/)                  allocation, errors, rng, atomic file writes
#   spec      (engine/spec/)                  the job document (layers listed in spec/table.h)
#   io        (engine/io/)                    result.h5, VTK, checkpoints: arrays, never the simulation
#   core      (engine/core/)                  grid, FFT, fluid, profiles, coupling, particles, forces
#   modes     (engine/modes/)                 navier_stokes, shear, electrolyte (sp_mode_ops)
#   run       (engine/run/)                   the public sp_sim_* API and the run driver
#
#   base <- spec <- io <- core <- modes <- run
#
# Every source is listed: a new file has to be placed in a layer on purpose.
function(sp_engine_layer name)
  cmake_parse_arguments(A "" "" "SOURCES;SEES;LIBS" ${ARGN})
  add_library(${name} OBJECT ${A_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/include)
  foreach(d ${A_SEES})
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/${d})
  endforeach()
  target_compile_definitions(${name} PRIVATE SP_BUILDING_LIBRARY)
  target_link_libraries(${name} PRIVATE OpenMP::OpenMP_C ${A_LIBS})
  if(SP_MPI)
    target_compile_definitions(${name} PRIVATE SP_HAVE_MPI=1)
    target_link_libraries(${name} PRIVATE MPI::MPI_C)
  endif()
endfunction()

# base and spec have their own CMakeLists.txt (include path: include/,
# base, spec only -- they cannot see the simulation).
add_subdirectory(base)
add_subdirectory(spec)

sp_engine_layer(spflow_io
  SOURCES io/io_ckpt.c io/io_hdf5.c io/io_vtk.c
  SEES . base io)
target_include_directories(spflow_io PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
target_compile_definitions(spflow_io PRIVATE ${HDF5_C_DEFINITIONS} ${HDF5_DEFINITIONS})

sp_engine_layer(spflow_core
  SOURCES core/coupling.c core/fft.c core/fluid.c core/forces.c core/grid.c core/init.c
          core/particles.c core/profile.c core/state.c core/thermal.c
  SEES . base io core
  LIBS PkgConfig::FFTW3)
target_include_directories(spflow_core SYSTEM PRIVATE ${RANDOM123_INCLUDE_DIR})

sp_engine_layer(spflow_modes
  SOURCES modes/electrolyte.c modes/modes.c modes/navier_stokes.c modes/shear.c
  modes/shear_le.c modes/rheology.c
  SEES . base io core modes
  LIBS PkgConfig::FFTW3)

sp_engine_layer(spflow_run
  SOURCES run/analyze.c run/run.c run/sim.c
  SEES . base spec io core modes run
  LIBS PkgConfig::FFTW3 PkgConfig::CJSON)

add_library(spflow_engine STATIC
  $<TARGET_OBJECTS:spflow_base> $<TARGET_OBJECTS:spflow_spec> $<TARGET_OBJECTS:spflow_io>
  $<TARGET_OBJECTS:spflow_core> $<TARGET_OBJECTS:spflow_modes> $<TARGET_OBJECTS:spflow_run>)
add_library(spflow::engine ALIAS spflow_engine)
target_include_directories(spflow_engine PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(spflow_engine PRIVATE ${SP_FFTW3_MPI} ${FFTW3_OMP_LIB} PkgConfig::FFTW3
  PkgConfig::CJSON ${HDF5_C_LIBRARIES} ${HDF5_LIBRARIES})
if(SP_MPI)
  # PUBLIC: the programs and tests that link the engine see SP_HAVE_MPI
  # (and mpi.h) too.
  target_compile_definitions(spflow_engine PUBLIC SP_HAVE_MPI=1)
  target_link_libraries(spflow_engine PUBLIC MPI::MPI_C)
endif()
if(M_LIB)
  target_link_libraries(spflow_engine PUBLIC ${M_LIB})
endif()
target_link_libraries(spflow_engine PUBLIC OpenMP::OpenMP_C)

# Internal headers for the tests and benchmarks, which may look inside.
set(SP_ENGINE_INTERNAL_INCLUDES
  ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/base ${CMAKE_CURRENT_SOURCE_DIR}/spec
  ${CMAKE_CURRENT_SOURCE_DIR}/io ${CMAKE_CURRENT_SOURCE_DIR}/core
  ${CMAKE_CURRENT_SOURCE_DIR}/modes ${CMAKE_CURRENT_SOURCE_DIR}/run
  CACHE INTERNAL "engine include directories for tests and benchmarks")
