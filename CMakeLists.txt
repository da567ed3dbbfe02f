cmake_minimum_required(VERSION 3.22)
project(asered VERSION 0.1.0 LANGUAGES C CXX)

option(ASE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ASE_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(ASE_WARNINGS "Compile project targets with -Wall -Wextra" ON)

# C++17 for every target (gcc 12 defaults to it, clang 14 to C++14).
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
# Position-independent code everywhere: the static layers link into the
# shared client library (libasered-client) as well as into the programs.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

# Sanitizer trees (deploy/sanitize.sh): every target of this project, the
# generated wire types included, is instrumented; the Debian libraries (Fast
# DDS, OpenBLAS, SuiteSparse, matio, SQLite) are not. Any report aborts the
# process (-fno-sanitize-recover), so a test that triggers one fails.
# ASE_FUZZ (clang only, with address,undefined) adds libFuzzer's coverage
# instrumentation to every target and builds the fuzz targets (tests/fuzz/),
# so one tree serves the sanitized test suite and the fuzzers.
set(ASE_SANITIZE "" CACHE STRING "Sanitizers for every target: address,undefined or thread (empty: none)")
option(ASE_FUZZ "Build the libFuzzer targets (clang, ASE_SANITIZE=address,undefined)" OFF)
# The TSan tree leaves the single-threaded numerics layers uninstrumented
# (they still link into every program): it tests the service's threads, and
# instrumenting those layers doubled their compile time for no thread.
set(ASE_SANITIZE_SKIP "" CACHE STRING "Numerics layers (ase_layer names) compiled without the sanitizer")
# ...or not compiled at all: the layers of ASE_SANITIZE_SKIP taken as they
# are from a release tree built from the same sources (its lib<layer>.a,
# gcc, uninstrumented as they would be here). CI's TSan tree does this after
# the release build (deploy/sanitize.sh, ASE_TSAN_LAYERS_FROM): it saves
# compiling 30 of the tree's translation units.
set(ASE_PREBUILT_LAYERS_DIR "" CACHE PATH "A release build tree whose ASE_SANITIZE_SKIP layers are linked instead of built")
if(ASE_SANITIZE)
  if(NOT ASE_SANITIZE MATCHES "^(address,undefined|thread)$")
    message(FATAL_ERROR "ASE_SANITIZE=${ASE_SANITIZE}: use address,undefined or thread")
  endif()
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    set(ase_debug_info -gline-tables-only)
  else()
    set(ase_debug_info -g1)
  endif()
  add_compile_options(-fsanitize=${ASE_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer
                      ${ase_debug_info})
  add_link_options(-fsanitize=${ASE_SANITIZE})
endif()
if(ASE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang" OR NOT ASE_SANITIZE STREQUAL "address,undefined")
    message(FATAL_ERROR "ASE_FUZZ needs clang and ASE_SANITIZE=address,undefined (deploy/sanitize.sh asan)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(CLI11 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)

# SuiteSparse (Debian 12 libsuitesparse-dev): UMFPACK and CHOLMOD for the
# sparse shifted solves of the low-rank ADI method
# (common/sparse/shifted_solver.cpp).
find_path(UMFPACK_INCLUDE_DIR umfpack.h PATH_SUFFIXES suitesparse)
find_library(UMFPACK_LIBRARY umfpack)
find_library(CHOLMOD_LIBRARY cholmod)
find_library(AMD_LIBRARY amd)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig)
foreach(v UMFPACK_INCLUDE_DIR UMFPACK_LIBRARY CHOLMOD_LIBRARY AMD_LIBRARY SUITESPARSECONFIG_LIBRARY)
  if(NOT ${v})
    message(FATAL_ERROR "SuiteSparse not found (${v}): install libsuitesparse-dev "
                        "(umfpack.h in /usr/include/suitesparse, libumfpack, libcholmod, libamd, libsuitesparseconfig)")
  endif()
endforeach()

function(ase_warnings target)
  if(ASE_WARNINGS)
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  endif()
endfunction()

# The numerics, one static library per layer (common/<layer>/); a layer links
# only the layers below it, so a lower layer cannot reach up:
#   core <- linalg <- reduction <- sparse <- aeroelastic <- io <- jobs
#                  <- control ------------------------------------^
# No DDS in any of them.
function(ase_layer name)
  cmake_parse_arguments(L "" "" "SOURCES;DEPS;PRIVATE_DEPS;PRIVATE_INCLUDES" ${ARGN})
  if(ASE_PREBUILT_LAYERS_DIR AND name IN_LIST ASE_SANITIZE_SKIP)
    set(archive ${ASE_PREBUILT_LAYERS_DIR}/lib${name}.a)
    if(NOT EXISTS ${archive})
      message(FATAL_ERROR "ASE_PREBUILT_LAYERS_DIR: ${archive} does not exist (build the release tree first)")
    endif()
    add_library(${name} STATIC IMPORTED GLOBAL)
    set_target_properties(${name} PROPERTIES IMPORTED_LOCATION ${archive})
    # A static archive's private dependencies are its users' to link.
    target_link_libraries(${name} INTERFACE ${L_DEPS} ${L_PRIVATE_DEPS})
    return()
  endif()
  add_library(${name} STATIC ${L_SOURCES})
  target_link_libraries(${name} PUBLIC ${L_DEPS} PRIVATE ${L_PRIVATE_DEPS})
  target_include_directories(${name} PRIVATE ${L_PRIVATE_INCLUDES})
  ase_warnings(${name})
  if(name IN_LIST ASE_SANITIZE_SKIP)
    target_compile_options(${name} PRIVATE -fno-sanitize=all)
  endif()
endfunction()

ase_layer(ase_core
  SOURCES common/core/state_space.cpp common/core/checks.cpp common/core/thread_pool.cpp
          common/core/blas_threads.cpp common/core/allocator.cpp
  DEPS Eigen3::Eigen Threads::Threads PkgConfig::OPENBLAS)
if(ASE_SANITIZE STREQUAL "thread")
  # What clang 14's TSan does not intercept (see the file).
  target_sources(ase_core PRIVATE common/core/tsan_clocklock.cpp)
  add_link_options(-Wl,--undefined=pthread_mutex_clocklock)
endif()
target_include_directories(ase_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_compile_features(ase_core PUBLIC cxx_std_17)
# Eigen hands its large matrix products to OpenBLAS's DGEMM (blocked,
# multithreaded kernels) instead of its own single-threaded GEMM. PUBLIC so
# every translation unit instantiates Eigen's products the same way.
target_compile_definitions(ase_core PUBLIC EIGEN_USE_BLAS)

ase_layer(ase_linalg
  SOURCES common/linalg/lapack.cpp common/linalg/lyapunov.cpp common/linalg/riccati.cpp
          common/linalg/stable_split.cpp
  DEPS ase_core)

ase_layer(ase_reduction
  SOURCES common/reduction/time_scaling.cpp common/reduction/gramians.cpp
          common/reduction/conditioning.cpp common/reduction/balanced_truncation.cpp
          common/reduction/frequency_response.cpp common/reduction/hinf_norm.cpp common/reduction/alpha_sweep.cpp
          common/reduction/square_root.cpp common/reduction/parametric.cpp
          common/reduction/frequency_limited.cpp
  DEPS ase_linalg)

ase_layer(ase_sparse
  SOURCES common/sparse/shifted_solver.cpp common/sparse/sparse_model.cpp
          common/sparse/lowrank_adi.cpp common/sparse/lowrank_balanced_truncation.cpp
          common/sparse/lowrank_frequency_limited.cpp
  DEPS ase_reduction
  PRIVATE_DEPS ${UMFPACK_LIBRARY} ${CHOLMOD_LIBRARY} ${AMD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY}
  PRIVATE_INCLUDES ${UMFPACK_INCLUDE_DIR})

ase_layer(ase_aeroelastic
  SOURCES common/aeroelastic/aero_strip.cpp common/aeroelastic/rfa.cpp
          common/aeroelastic/ase_model.cpp common/aeroelastic/wing_generator.cpp
          common/aeroelastic/flutter.cpp common/aeroelastic/sparse_wing.cpp
  DEPS ase_sparse)

ase_layer(ase_control
  SOURCES common/control/controller_synthesis.cpp common/control/controller_reduction.cpp
  DEPS ase_reduction)

ase_layer(ase_io
  SOURCES common/io/json.cpp common/io/mat.cpp common/io/model_file.cpp common/io/ase_json.cpp
          common/io/sparse_file.cpp common/io/family_file.cpp common/io/mat_check.cpp
  DEPS ase_aeroelastic nlohmann_json::nlohmann_json
  PRIVATE_DEPS PkgConfig::MATIO ZLIB::ZLIB)

ase_layer(ase_jobs
  SOURCES common/jobs/job.cpp common/jobs/job_support.cpp common/jobs/sweep_job.cpp common/jobs/reduce_job.cpp
          common/jobs/analyze_job.cpp common/jobs/synthesis_job.cpp common/jobs/study_job.cpp
  DEPS ase_io ase_control)

# The wire: IDL types (generated into the build tree) and the one conversion
# layer between them and the core types.
add_subdirectory(idl)
add_library(ase_wire common/wire/convert.cpp common/wire/request_limits.cpp)
target_link_libraries(ase_wire PUBLIC ase_jobs ase_idl)
ase_warnings(ase_wire)

# DDS entities (RAII, QoS per topic), shared by server and client.
add_library(ase_dds common/dds/dds_support.cpp common/dds/security.cpp)
target_include_directories(ase_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(ase_dds PUBLIC ase_idl)
ase_warnings(ase_dds)

add_library(ase_server server/reduction_server.cpp server/job_execution.cpp server/job_journal.cpp
            server/state_dir.cpp server/job_table.cpp server/job_table_watch.cpp server/job_table_recovery.cpp
            server/publisher.cpp server/peers.cpp server/study_points.cpp
            server/model_cache.cpp server/intake.cpp server/workers.cpp server/recovery.cpp server/budgets.cpp)
target_include_directories(ase_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/server)
target_link_libraries(ase_server PUBLIC ase_wire ase_dds PRIVATE SQLite::SQLite3 nlohmann_json::nlohmann_json)
target_compile_definitions(ase_server PRIVATE ASE_VERSION="${PROJECT_VERSION}")
ase_warnings(ase_server)

# Command-line support shared by both programs (CLI11).
add_library(ase_cli common/cli/cli_support.cpp)
target_include_directories(ase_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(ase_cli PUBLIC CLI11::CLI11)
target_compile_features(ase_cli PUBLIC cxx_std_17)
ase_warnings(ase_cli)

add_executable(asered server/main.cpp)
target_link_libraries(asered PRIVATE ase_server ase_cli)
ase_warnings(asered)

add_library(ase_client client/client.cpp client/servers.cpp client/models.cpp client/submit.cpp client/wait.cpp
            client/jobs.cpp)
target_include_directories(ase_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/client)
target_link_libraries(ase_client PUBLIC ase_wire ase_dds)
ase_warnings(ase_client)

# Figures of result documents (gnuplot at run time; see client/plot/plot.h).
add_library(ase_plot client/plot/gnuplot.cpp client/plot/figure.cpp client/plot/plot_reduce.cpp
            client/plot/plot_sweep.cpp client/plot/plot_analyze.cpp client/plot/plot_synthesis.cpp
            client/plot/plot_study.cpp)
target_include_directories(ase_plot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/client ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(ase_plot PUBLIC nlohmann_json::nlohmann_json)
target_compile_features(ase_plot PUBLIC cxx_std_17)
ase_warnings(ase_plot)

# The job commands' options, one definition for ase-client and the library.
add_library(ase_job_options client/cli/job_options.cpp)
target_include_directories(ase_job_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/client)
target_link_libraries(ase_job_options PUBLIC ase_client ase_cli ase_plot)
ase_warnings(ase_job_options)

add_executable(ase-client client/main.cpp client/cli/job_commands.cpp client/cli/service_commands.cpp
               client/cli/local_commands.cpp client/cli/session.cpp client/cli/print.cpp
               client/cli/embedded.cpp)
target_link_libraries(ase-client PRIVATE ase_job_options ase_client ase_server ase_cli ase_plot)
ase_warnings(ase-client)

# The installed C++ client library (asered/client.h; docs/api.md): a shared
# library exporting only namespace asered (client/api/asered-client.map),
# with the DDS client, the wire and the job layer linked in privately.
add_library(asered_client SHARED client/api/client_api.cpp)
set_target_properties(asered_client PROPERTIES OUTPUT_NAME asered-client EXPORT_NAME client
                      VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
                      LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/client/api/asered-client.map)
target_include_directories(asered_client PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/client/include>
                                                $<INSTALL_INTERFACE:include>)
target_link_libraries(asered_client PUBLIC Eigen3::Eigen PRIVATE ase_job_options ase_client ase_server)
target_link_options(asered_client PRIVATE -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/client/api/asered-client.map)
if(NOT ASE_SANITIZE)
  # (A sanitized shared library leaves the runtime's symbols to the program.)
  target_link_options(asered_client PRIVATE -Wl,--no-undefined)
endif()
ase_warnings(asered_client)
add_library(asered::client ALIAS asered_client)

# The Python module `asered` (python/; docs/api.md): pybind11 over the client
# library, built into build/python/asered (PYTHONPATH=build/python). Not in
# the sanitizer trees: a sanitized extension needs a sanitized interpreter.
if(NOT ASE_SANITIZE)
  # Debian's interpreter, whose packages (python3-numpy, python3-pytest)
  # deploy/install-deps.sh installs, rather than one first on PATH (pyenv).
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 2.6 CONFIG REQUIRED)
  pybind11_add_module(_asered python/asered_module.cpp)
  target_link_libraries(_asered PRIVATE asered_client)
  set_target_properties(_asered PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/asered)
  configure_file(python/asered/__init__.py ${CMAKE_BINARY_DIR}/python/asered/__init__.py COPYONLY)
endif()

# Install rules and the Debian package (`cpack -G DEB` in the build folder):
# the two programs, the profiles, the systemd unit with its user (postinst)
# and state directory, the example.
include(GNUInstallDirs)
# Four Debian packages (components): asered (the server, ase-client, the
# profiles, the unit, the docs: every rule without a COMPONENT),
# libasered-client0.1 (the shared library), libasered-client-dev (header,
# CMake package, pkg-config file, examples/cpp) and python3-asered.
set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME server)
install(TARGETS asered ase-client RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES deploy/fastdds-loopback.xml deploy/fastdds-lan.xml DESTINATION ${CMAKE_INSTALL_DATADIR}/asered)
install(FILES deploy/fastdds-loopback.xml DESTINATION /etc/asered RENAME fastdds.xml)
install(FILES deploy/asered.service DESTINATION lib/systemd/system)
install(PROGRAMS deploy/security/keystore.sh DESTINATION ${CMAKE_INSTALL_DATADIR}/asered/security)
install(FILES examples/hammerand3.json DESTINATION ${CMAKE_INSTALL_DATADIR}/asered/examples)
install(FILES README.md idl/result-schema.json DESTINATION ${CMAKE_INSTALL_DOCDIR})
# The pages README.md links to (docs/*.md) and their figures.
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs FILES_MATCHING PATTERN "*.md" PATTERN "*.png")
install(FILES idl/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} RENAME wire-contract.md)
# The client library: find_package(asered CONFIG) (target asered::client)
# and pkg-config asered-client.
include(CMakePackageConfigHelpers)
install(TARGETS asered_client EXPORT asered-targets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT lib NAMELINK_COMPONENT dev)
install(FILES client/include/asered/client.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/asered COMPONENT dev)
install(FILES examples/cpp/CMakeLists.txt examples/cpp/reduce_example.cpp
        DESTINATION ${CMAKE_INSTALL_DATADIR}/asered/examples/cpp COMPONENT dev)
# The Python module where Debian's python3 looks for packages (prefix /usr:
# /usr/lib/python3/dist-packages/asered; another prefix needs PYTHONPATH).
if(TARGET _asered)
  install(TARGETS _asered LIBRARY DESTINATION lib/python3/dist-packages/asered COMPONENT python)
  install(FILES python/asered/__init__.py DESTINATION lib/python3/dist-packages/asered COMPONENT python)
  install(FILES examples/python/reduce_niconet.py DESTINATION ${CMAKE_INSTALL_DATADIR}/asered/examples/python
          COMPONENT python)
endif()
install(EXPORT asered-targets NAMESPACE asered:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/asered COMPONENT dev)
configure_package_config_file(client/api/asered-config.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/asered-config.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/asered)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/asered-config-version.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/asered-config.cmake ${CMAKE_CURRENT_BINARY_DIR}/asered-config-version.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/asered COMPONENT dev)
file(RELATIVE_PATH ASE_PC_TO_PREFIX "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
configure_file(client/api/asered-client.pc.in ${CMAKE_CURRENT_BINARY_DIR}/asered-client.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/asered-client.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT dev)
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME asered)
set(CPACK_PACKAGE_CONTACT "asered maintainers <asered@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "aeroservoelastic model reduction and control-law synthesis server (Fast DDS)")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_DEBIAN_ENABLE_COMPONENT_DEPENDS ON)  # "Depends: libasered-client0.1 (= version)"
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(ase_lib_package libasered-client${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
# asered
set(CPACK_DEBIAN_SERVER_PACKAGE_NAME asered)
set(CPACK_DEBIAN_SERVER_PACKAGE_DEPENDS "adduser")
set(CPACK_DEBIAN_SERVER_PACKAGE_RECOMMENDS "gnuplot-nox, fonts-dejavu-core, openssl")
set(CPACK_DEBIAN_SERVER_PACKAGE_CONTROL_EXTRA
    ${CMAKE_CURRENT_SOURCE_DIR}/deploy/debian/postinst ${CMAKE_CURRENT_SOURCE_DIR}/deploy/debian/prerm
    ${CMAKE_CURRENT_SOURCE_DIR}/deploy/debian/conffiles)
set(CPACK_DEBIAN_SERVER_DESCRIPTION
    "aeroservoelastic model reduction and control-law synthesis server (Fast DDS)\n asered serves alpha sweeps, balanced truncation, envelope studies, flutter analyses and\n reduced-order controller synthesis over DDS; ase-client is its command line.")
# libasered-client0.1: the runtime library (ldconfig in its maintainer scripts).
set(CPACK_DEBIAN_LIB_PACKAGE_NAME ${ase_lib_package})
set(CPACK_DEBIAN_LIB_PACKAGE_SECTION libs)
set(CPACK_DEBIAN_LIB_PACKAGE_GENERATE_SHLIBS ON)
set(CPACK_DEBIAN_LIB_DESCRIPTION "asered client library (runtime)\n The C++ client of the asered reduction service (libasered-client).")
# libasered-client-dev: nothing to compute shlibs of (headers, CMake files).
set(CPACK_DEBIAN_DEV_PACKAGE_NAME libasered-client-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_DEV_PACKAGE_SHLIBDEPS OFF)
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS "libeigen3-dev (>= 3.4)")
set(CPACK_COMPONENT_DEV_DEPENDS lib)
set(CPACK_DEBIAN_DEV_DESCRIPTION
    "asered client library (development files)\n asered/client.h, the CMake package (find_package(asered), asered::client), the\n pkg-config file asered-client and examples/cpp.")
# python3-asered: its extension links the library of the package above,
# which dpkg-shlibdeps cannot find before it is installed: the dependencies
# are stated (the interpreter the module was built for, NumPy, the C++ runtime).
set(CPACK_DEBIAN_PYTHON_PACKAGE_NAME python3-asered)
set(CPACK_DEBIAN_PYTHON_PACKAGE_SECTION python)
set(CPACK_DEBIAN_PYTHON_PACKAGE_SHLIBDEPS OFF)
if(TARGET _asered)
  set(CPACK_DEBIAN_PYTHON_PACKAGE_DEPENDS
      "python3 (>= ${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}), python3 (<< ${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}.99), python3-numpy, libstdc++6, libc6")
endif()
set(CPACK_DEBIAN_PYTHON_PACKAGE_RECOMMENDS "python3-matplotlib")
set(CPACK_COMPONENT_PYTHON_DEPENDS lib)
set(CPACK_DEBIAN_PYTHON_DESCRIPTION "Python client of the asered reduction service\n import asered: jobs with NumPy arrays in and out.")
include(CPack)

if(ASE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
