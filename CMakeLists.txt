cmake_minimum_required(VERSION 3.22)
project(asered VERSION 0.1.0 LANGUAGES C CXX)

option(ASE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ASE_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(ASE_WARNINGS "Compile project targets with -Wall -Wextra" ON)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)

# SuiteSparse (Debian 12 libsuitesparse-dev): UMFPACK for the sparse shifted
# solves of the low-rank ADI method (common/shifted_solver.cpp).
find_path(UMFPACK_INCLUDE_DIR umfpack.h PATH_SUFFIXES suitesparse)
find_library(UMFPACK_LIBRARY umfpack)
find_library(AMD_LIBRARY amd)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig)
foreach(v UMFPACK_INCLUDE_DIR UMFPACK_LIBRARY AMD_LIBRARY SUITESPARSECONFIG_LIBRARY)
  if(NOT ${v})
    message(FATAL_ERROR "SuiteSparse not found (${v}): install libsuitesparse-dev "
                        "(umfpack.h in /usr/include/suitesparse, libumfpack, libamd, libsuitesparseconfig)")
  endif()
endforeach()

function(ase_warnings target)
  if(ASE_WARNINGS)
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  endif()
endfunction()

# The numerics library: no DDS.
add_library(ase_core
  common/state_space.cpp
  common/lapack.cpp
  common/lyapunov.cpp
  common/riccati.cpp
  common/time_scaling.cpp
  common/gramians.cpp
  common/conditioning.cpp
  common/stable_split.cpp
  common/balanced_truncation.cpp
  common/frequency_response.cpp
  common/alpha_sweep.cpp
  common/thread_pool.cpp
  common/jobs.cpp
  common/aero_strip.cpp
  common/rfa.cpp
  common/ase_model.cpp
  common/wing_generator.cpp
  common/flutter.cpp
  common/controller_synthesis.cpp
  common/synthesis_job.cpp
  common/io/json.cpp
  common/io/mat.cpp
  common/io/model_file.cpp
  common/io/ase_json.cpp
  common/shifted_solver.cpp
  common/sparse_model.cpp
  common/lowrank_adi.cpp
  common/lowrank_balanced_truncation.cpp
  common/sparse_wing.cpp
)
target_include_directories(ase_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_compile_features(ase_core PUBLIC cxx_std_17)
# Eigen hands its large matrix products to OpenBLAS's DGEMM (blocked,
# multithreaded kernels) instead of its own single-threaded GEMM. PUBLIC so
# every translation unit instantiates Eigen's products the same way.
target_compile_definitions(ase_core PUBLIC EIGEN_USE_BLAS)
target_link_libraries(ase_core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads PkgConfig::OPENBLAS
  PRIVATE PkgConfig::MATIO ${UMFPACK_LIBRARY} ${AMD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY})
target_include_directories(ase_core PRIVATE ${UMFPACK_INCLUDE_DIR})
ase_warnings(ase_core)

# The wire: IDL types (generated into the build tree) and the one conversion
# layer between them and the core types.
add_subdirectory(idl)
add_library(ase_wire common/wire/convert.cpp)
target_link_libraries(ase_wire PUBLIC ase_core ase_idl)
ase_warnings(ase_wire)

# DDS entities (RAII, QoS per topic), shared by server and client.
add_library(ase_dds server/dds_support.cpp)
target_include_directories(ase_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/server)
target_link_libraries(ase_dds PUBLIC ase_idl)
ase_warnings(ase_dds)

add_library(ase_server server/reduction_server.cpp)
target_include_directories(ase_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/server)
target_link_libraries(ase_server PUBLIC ase_wire ase_dds)
ase_warnings(ase_server)

add_executable(asered server/main.cpp)
target_link_libraries(asered PRIVATE ase_server)
ase_warnings(asered)

add_library(ase_client client/client.cpp)
target_include_directories(ase_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/client)
target_link_libraries(ase_client PUBLIC ase_wire ase_dds)
ase_warnings(ase_client)

add_executable(ase-client client/main.cpp)
target_link_libraries(ase-client PRIVATE ase_client ase_server)
ase_warnings(ase-client)

if(ASE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
