cmake_minimum_required(VERSION 3.25)
project(granular_isph VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
option(GRANULAR_ISPH_WERROR "Treat compiler warnings as errors" ON)
# Off by default: Debian 12's GCC 12.2 miscompiles some constant vectors at 512 bits (-mavx512f, as
# -march=native gives on an AVX-512 machine: a {1,1,1,1,1,0,0,0} of doubles came out all ones;
# docs/performance.md "AVX-512 at run time"). The neighbour search's AVX-512 loop is chosen at run time
# in the generic build. On, the build is for the building machine with vectors of at most 256 bits.
option(GRANULAR_ISPH_NATIVE "Compile for the building machine's instruction set (-march=native, 256-bit vectors)"
       OFF)

find_package(MPI REQUIRED COMPONENTS C CXX)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PETSC REQUIRED IMPORTED_TARGET petsc)
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5-openmpi)
find_path(METIS_INCLUDE_DIR metis.h REQUIRED)
find_library(METIS_LIBRARY metis REQUIRED)
find_package(GTest REQUIRED)
# Debian's python3 carries h5py/numpy/matplotlib; a pyenv python3 earlier on PATH does not.
find_program(GRANULAR_ISPH_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
find_program(MPIEXEC_BIN NAMES mpirun mpiexec REQUIRED)

set(warning_flags -Wall -Wextra -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wno-cast-function-type)
if(GRANULAR_ISPH_WERROR)
  list(APPEND warning_flags -Werror)
endif()

file(GLOB core_sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*.cpp)
list(REMOVE_ITEM core_sources ${CMAKE_SOURCE_DIR}/src/main.cpp)
add_library(granular_isph_core STATIC ${core_sources})
target_include_directories(granular_isph_core PUBLIC ${CMAKE_SOURCE_DIR}/include)
# PETSc, HDF5 and MPI headers are third-party: no warnings from them.
target_include_directories(granular_isph_core SYSTEM PUBLIC ${PETSC_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS}
                                                            ${METIS_INCLUDE_DIR})
target_link_libraries(granular_isph_core PUBLIC PkgConfig::PETSC PkgConfig::HDF5 ${METIS_LIBRARY} MPI::MPI_CXX)
target_compile_options(granular_isph_core PRIVATE ${warning_flags})
if(GRANULAR_ISPH_NATIVE)
  # -ffp-contract=off: no fused multiply-adds, so the results are the same bits as the generic build's
  target_compile_options(granular_isph_core PUBLIC -march=native -mprefer-vector-width=256 -ffp-contract=off)
endif()
target_compile_definitions(granular_isph_core PUBLIC GRANULAR_ISPH_VERSION="${PROJECT_VERSION}")
# The neighbour search's kernel loop vectorises only when sqrt need not set errno (its arguments are
# squared distances, never negative): the same results, without a library call per pair.
# The same for the Wendland loop in kernel.cpp. Both have AVX2 clones chosen at run time; no fused
# multiply-adds there either, so every clone gives the same bits.
set_source_files_properties(${CMAKE_SOURCE_DIR}/src/neighbors.cpp ${CMAKE_SOURCE_DIR}/src/kernel.cpp
                            PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-ffp-contract=off")

add_executable(granular_isph src/main.cpp)
target_link_libraries(granular_isph PRIVATE granular_isph_core)
target_compile_options(granular_isph PRIVATE ${warning_flags})

enable_testing()
add_subdirectory(tests)
