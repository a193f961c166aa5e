cmake_minimum_required(VERSION 3.20)
project(spflow VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 17)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_C_VISIBILITY_PRESET hidden)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
include(CTest)
include(GNUInstallDirs)

option(SP_BUILD_SERVER "Build the spflowd daemon" ON)
option(SP_WERROR "Treat warnings as errors" OFF)
option(SP_ASAN "AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(SP_TSAN "ThreadSanitizer (scripts/fuzz tsan: the daemon's tests)" OFF)
option(SP_FUZZ "libFuzzer harnesses in fuzz/ (clang; scripts/fuzz)" OFF)

find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)

# MPI build (issue 10, docs/scaling.md): OpenMPI + fftw3-mpi + parallel
# HDF5.  ON by default when MPI and fftw3-mpi are found; -DSP_MPI=OFF builds
# the serial engine.  The HDF5 flavour follows the choice deliberately: the
# MPI build needs the parallel library (collective writes of slabs), the
# serial build the serial one.  Installing libhdf5-openmpi-dev switches
# Debian's hdf5.pc to the MPI flavour, so neither pkg-config's default nor
# FindHDF5's first guess can be trusted: HDF5_PREFER_PARALLEL picks h5pcc or
# h5cc and HDF5_IS_PARALLEL is checked.
find_package(MPI COMPONENTS C QUIET)
find_library(FFTW3_MPI_LIB fftw3_mpi)
if(MPI_C_FOUND AND FFTW3_MPI_LIB)
  set(SP_MPI_DEFAULT ON)
else()
  set(SP_MPI_DEFAULT OFF)
endif()
option(SP_MPI "Build the MPI engine (FFTW-MPI slabs, parallel HDF5)" ${SP_MPI_DEFAULT})
if(SP_MPI)
  if(NOT MPI_C_FOUND OR NOT FFTW3_MPI_LIB)
    message(FATAL_ERROR "SP_MPI=ON needs MPI (libopenmpi-dev) and fftw3-mpi (libfftw3-mpi-dev)")
  endif()
  set(HDF5_PREFER_PARALLEL TRUE)
  set(SP_FFTW3_MPI ${FFTW3_MPI_LIB}) # before fftw3_omp and fftw3 on the link line
else()
  set(HDF5_PREFER_PARALLEL FALSE)
endif()
find_package(HDF5 REQUIRED COMPONENTS C)
if(SP_MPI AND NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "SP_MPI=ON needs parallel HDF5 (libhdf5-openmpi-dev); found a serial HDF5")
endif()
if(NOT SP_MPI AND HDF5_IS_PARALLEL)
  message(FATAL_ERROR "SP_MPI=OFF found a parallel HDF5 first; install libhdf5-dev (serial)")
endif()
if(HDF5_IS_PARALLEL)
  # parallel HDF5's headers include mpi.h: every user of HDF5 (engine,
  # daemon, tests) needs MPI's headers and library
  list(APPEND HDF5_C_INCLUDE_DIRS ${MPI_C_INCLUDE_DIRS})
  list(APPEND HDF5_C_LIBRARIES MPI::MPI_C)
endif()
message(STATUS "spflow: SP_MPI=${SP_MPI}, HDF5 ${HDF5_VERSION} parallel=${HDF5_IS_PARALLEL}")
find_package(OpenMP REQUIRED COMPONENTS C)
find_library(FFTW3_OMP_LIB fftw3_omp REQUIRED)
find_library(M_LIB m)
# Random123 (librandom123-dev, header-only): the Philox counter-based
# generator of the thermal noise (engine/core/thermal.c)
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)

# Same flags everywhere: warnings, no FP contraction (results must not
# depend on whether the compiler fuses a*b+c).
add_compile_options(-Wall -Wextra -Wpedantic -ffp-contract=off)
if(SP_WERROR)
  add_compile_options(-Werror)
endif()
if(SP_ASAN)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(SP_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
if(SP_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
add_compile_definitions(_POSIX_C_SOURCE=200809L)

# ---- engine library (engine/CMakeLists.txt: one object library per layer) ---
add_subdirectory(engine)

# ---- command-line program ----------------------------------------------------
file(GLOB SP_CLI_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cli/*.c)
add_executable(spflow ${SP_CLI_SOURCES})
target_link_libraries(spflow PRIVATE spflow_engine)
if(EXISTS ${PROJECT_SOURCE_DIR}/cli/CMakeLists.txt)
  include(${PROJECT_SOURCE_DIR}/cli/CMakeLists.txt)
endif()

# ---- daemon ------------------------------------------------------------------
if(SP_BUILD_SERVER AND EXISTS ${PROJECT_SOURCE_DIR}/server/CMakeLists.txt)
  add_subdirectory(server)
endif()

if(SP_FUZZ)
  add_subdirectory(fuzz)
endif()

# ---- benchmarks and tests ----------------------------------------------------
if(EXISTS ${PROJECT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()

install(TARGETS spflow spflow_engine EXPORT spflowTargets
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/spflow DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
