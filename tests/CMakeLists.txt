find_package(GTest REQUIRED)
include(GoogleTest)

# Time limits: T<seconds>, scaled by 5 in a sanitizer tree (its tests run
# 2-10 times slower).
set(ase_timeout_scale 1)
if(ASE_SANITIZE)
  set(ase_timeout_scale 5)
endif()
foreach(s 60 120 300 600 900 1200)
  math(EXPR T${s} "${s} * ${ase_timeout_scale}")
endforeach()

# Reference data lives outside the repository (../shared/data relative to the
# project root); tests read it from there and skip with a message when absent.
set(ASE_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "reference data folder")

add_library(ase_test_support STATIC support/test_data.cpp)
target_include_directories(ase_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ase_test_support PUBLIC ase_jobs GTest::gtest)
target_compile_definitions(ase_test_support PUBLIC ASE_SHARED_DATA_DIR="${ASE_SHARED_DATA_DIR}")

# Unit tests mirror the layout of common/ (tests/<layer>/<module>_test.cpp).
set(ASE_UNIT_TESTS
  core/state_space_test
  core/allocator_test
  linalg/lyapunov_test
  linalg/riccati_test
  linalg/lapack_test
  reduction/time_scaling_test
  reduction/conditioning_test
  reduction/balanced_truncation_test
  reduction/frequency_response_test
  reduction/hinf_norm_test
  reduction/frequency_limited_test
  reduction/alpha_sweep_test
  reduction/reference_data_test
  reduction/square_root_test
  reduction/parametric_test
  io/io_test
  aeroelastic/ase_model_test
  aeroelastic/sparse_wing_test
  sparse/sparse_test
  sparse/lowrank_frequency_limited_test
  control/controller_synthesis_test
)
# io_test builds compressed MAT-file elements by hand.
find_package(ZLIB REQUIRED)
# Labels (deploy/sanitize.sh): "concurrency" for the tests the TSan tree
# runs (threads of the server, the thread pool, the two-thread Gramians);
# "stress" for the long process-level tests the sanitizer CI run leaves to
# the release suite.
set(ASE_CONCURRENCY_UNIT_TESTS state_space_test lyapunov_test)
foreach(path ${ASE_UNIT_TESTS})
  get_filename_component(t ${path} NAME)
  add_executable(${t} ${path}.cpp)
  target_link_libraries(${t} PRIVATE ase_test_support GTest::gmock GTest::gtest_main)
  if(t STREQUAL io_test)
    target_link_libraries(${t} PRIVATE ZLIB::ZLIB)
  endif()
  ase_warnings(${t})
  set(labels unit)
  if(t IN_LIST ASE_CONCURRENCY_UNIT_TESTS)
    list(APPEND labels concurrency)
  endif()
  gtest_discover_tests(${t} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${T600} LABELS "${labels}")
endforeach()

# Certified H-infinity against SLICOT AB13DD on the same error systems
# (libslicot-dev, installed by deploy/install-deps.sh).
find_library(ASE_SLICOT_LIBRARY slicot)
if(ASE_SLICOT_LIBRARY)
  add_executable(slicot_hinf_test reduction/slicot_hinf_test.cpp)
  target_link_libraries(slicot_hinf_test PRIVATE ase_test_support ${ASE_SLICOT_LIBRARY} GTest::gtest_main)
  ase_warnings(slicot_hinf_test)
  gtest_discover_tests(slicot_hinf_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${T600})
else()
  message(WARNING "libslicot not found: slicot_hinf_test (certified H-infinity against AB13DD) is not built")
endif()

# DDS loopback integration tests (in-process servers and clients, own domain ids).
add_executable(dds_service_test service/dds_service_test.cpp)
target_link_libraries(dds_service_test PRIVATE ase_test_support ase_server ase_client GTest::gmock GTest::gtest_main)
ase_warnings(dds_service_test)
gtest_discover_tests(dds_service_test DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS concurrency TIMEOUT ${T900} RUN_SERIAL TRUE
  ENVIRONMENT "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")

# The study coordinators' shared DDS entities (server/study_points.h).
add_executable(study_hub_test service/study_hub_test.cpp)
target_link_libraries(study_hub_test PRIVATE ase_server GTest::gtest_main)
ase_warnings(study_hub_test)
gtest_discover_tests(study_hub_test DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS concurrency TIMEOUT ${T60}
  ENVIRONMENT "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")

# The wire conversion and the job dispatcher.
add_executable(convert_test wire/convert_test.cpp)
target_link_libraries(convert_test PRIVATE ase_wire GTest::gmock GTest::gtest_main)
ase_warnings(convert_test)
gtest_discover_tests(convert_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${T120})

add_executable(job_handle_test service/job_handle_test.cpp)
target_include_directories(job_handle_test PRIVATE ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(job_handle_test PRIVATE ase_idl GTest::gtest_main)
ase_warnings(job_handle_test)
gtest_discover_tests(job_handle_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${T60})

add_executable(job_journal_test service/job_journal_test.cpp)
target_link_libraries(job_journal_test PRIVATE ase_server GTest::gtest_main)
ase_warnings(job_journal_test)
gtest_discover_tests(job_journal_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS concurrency TIMEOUT ${T60})

# Per-analyst budgets: floods of jobs, models and refusals (domains 163-166).
add_executable(budgets_test service/budgets_test.cpp)
target_link_libraries(budgets_test PRIVATE ase_test_support ase_server ase_client GTest::gmock GTest::gtest_main)
ase_warnings(budgets_test)
gtest_discover_tests(budgets_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS concurrency TIMEOUT ${T300} RUN_SERIAL TRUE
  ENVIRONMENT "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")

# Issue 29's floods at full scale against an asered process (domains 187-190).
add_executable(flood_test service/flood_test.cpp)
target_link_libraries(flood_test PRIVATE ase_test_support ase_client GTest::gmock GTest::gtest)
ase_warnings(flood_test)
add_test(NAME dds_floods COMMAND flood_test $<TARGET_FILE:asered> 187)
set_tests_properties(dds_floods PROPERTIES TIMEOUT ${T900} RUN_SERIAL TRUE
  ENVIRONMENT "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")

add_executable(job_table_test service/job_table_test.cpp)
target_link_libraries(job_table_test PRIVATE ase_server GTest::gtest_main)
ase_warnings(job_table_test)
gtest_discover_tests(job_table_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS concurrency TIMEOUT ${T60})

add_executable(fair_queue_test service/fair_queue_test.cpp)
target_include_directories(fair_queue_test PRIVATE ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(fair_queue_test PRIVATE GTest::gtest_main Threads::Threads)
ase_warnings(fair_queue_test)
gtest_discover_tests(fair_queue_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS concurrency TIMEOUT ${T60})

# The loopback transport's two sources (XML and code) are equal, field by field.
add_executable(guarded_type_test service/guarded_type_test.cpp)
target_link_libraries(guarded_type_test PRIVATE ase_dds ase_wire GTest::gtest_main)
ase_warnings(guarded_type_test)
gtest_discover_tests(guarded_type_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${T60})

add_executable(dds_profile_test service/dds_profile_test.cpp)
target_link_libraries(dds_profile_test PRIVATE ase_dds GTest::gtest_main)
target_compile_definitions(dds_profile_test PRIVATE ASE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
ase_warnings(dds_profile_test)
gtest_discover_tests(dds_profile_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${T60})

# Isolation proved with packets: in a private network namespace with a veth
# pair, every shipped loopback configuration puts 0 packets on the veth and a
# job still succeeds; UDP-only and LAN profiles are really in effect. Needs
# root (CI runs as root); skipped (77) without it.
add_test(NAME dds_isolation_packets
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/service/isolation_test.sh $<TARGET_FILE:asered>
          $<TARGET_FILE:ase-client> ${PROJECT_SOURCE_DIR})
# Serial: its LAN-profile check waits for multicast discovery on a veth pair,
# which missed its window once beside two other tests on this 2-core machine.
set_tests_properties(dds_isolation_packets PROPERTIES TIMEOUT ${T300} SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

# Separate processes: asered + ase-client over DDS, equal to --embedded bit
# for bit, SIGTERM shutdown.
add_test(NAME service_processes
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/service/service_test.sh $<TARGET_FILE:asered> $<TARGET_FILE:ase-client>
          ${PROJECT_SOURCE_DIR})
set_tests_properties(service_processes PROPERTIES TIMEOUT ${T300} RUN_SERIAL TRUE
  ENVIRONMENT "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")

# The same with DDS Security: a keystore, an enclave per analyst, an observer.
add_test(NAME service_processes_secure
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/service/service_test.sh $<TARGET_FILE:asered> $<TARGET_FILE:ase-client>
          ${PROJECT_SOURCE_DIR} secure)
set_tests_properties(service_processes_secure PROPERTIES TIMEOUT ${T300} RUN_SERIAL TRUE
  ENVIRONMENT "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")

# DDS Security: identities, per-analyst access, outsiders, encryption, removal.
add_executable(security_probe service/security_probe.cpp)
target_link_libraries(security_probe PRIVATE ase_dds)
add_test(NAME security_processes
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/service/security_test.sh $<TARGET_FILE:asered> $<TARGET_FILE:ase-client>
          $<TARGET_FILE:security_probe> ${PROJECT_SOURCE_DIR})
set_tests_properties(security_processes PROPERTIES TIMEOUT ${T600} RUN_SERIAL TRUE)

# Processes killed without cleanup (kill -9): the server keeps serving.
add_test(NAME crash_processes
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/service/crash_test.sh $<TARGET_FILE:asered> $<TARGET_FILE:ase-client>
          ${PROJECT_SOURCE_DIR})
set_tests_properties(crash_processes PROPERTIES TIMEOUT ${T300} RUN_SERIAL TRUE
  ENVIRONMENT "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")

# Exactly one terminal state on the paths beside the crash path: a locked
# state directory, SIGTERM with queued jobs, failover and a restart of the
# first server, a full disk (tmpfs), an empty journal, a read-only state
# directory, models across a kill -9 (tests/service/terminal_states_test.py).
add_test(NAME terminal_states
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/service/terminal_states_test.py $<TARGET_FILE:asered>
          $<TARGET_FILE:ase-client> ${PROJECT_SOURCE_DIR})
set_tests_properties(terminal_states PROPERTIES TIMEOUT ${T600} RUN_SERIAL TRUE
  ENVIRONMENT "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")

# Jobs through a server killed and restarted on its journal three times.
# 1000 one-job commands through five kill -9 and restarts on the journal, in
# the built-in configuration a user gets (one-job clients on UDPv4 only). With
# the loopback profile's shared memory in every client, 2 of 320 commands in
# two runs here found no server within 20 s while it was up
# (docs/team-server.md, "When a server or a client dies"); with the built-in
# configuration 0 of 1000 in a run with 36 restarts.
add_test(NAME restart_stress
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/service/restart_stress.py $<TARGET_FILE:asered>
          $<TARGET_FILE:ase-client> ${PROJECT_SOURCE_DIR})
set_tests_properties(restart_stress PROPERTIES TIMEOUT ${T1200} RUN_SERIAL TRUE)

# A Fast DDS Discovery Server, three servers and two clients, no multicast.
add_test(NAME discovery_server
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/service/discovery_server_test.sh $<TARGET_FILE:asered>
          $<TARGET_FILE:ase-client> ${PROJECT_SOURCE_DIR})
set_tests_properties(discovery_server PROPERTIES TIMEOUT ${T300} RUN_SERIAL TRUE)

# The Debian package: files, dependencies, conffile, maintainer scripts.
# Only from the release tree: the sanitizer trees build no Python module and
# their programs need the sanitizer runtime, so they package nothing a user
# would install (the test failed there on the missing python3-asered).
if(NOT ASE_SANITIZE)
  add_test(NAME deb_package COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/deb_package_test.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(deb_package PROPERTIES TIMEOUT ${T300} LABELS stress)
endif()

# The Python module against a real asered (domain 199) and embedded: pytest.
if(TARGET _asered)
  add_test(NAME python_module
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python_module PROPERTIES TIMEOUT ${T300} RUN_SERIAL TRUE
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;ASERED=$<TARGET_FILE:asered>;ASE_CLIENT=$<TARGET_FILE:ase-client>;ASE_DOMAIN=199;FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")
endif()

# The installed client library: header alone, exported symbols, examples/cpp
# built against the install by find_package and by pkg-config, run against
# asered (domain 197). Skipped in the sanitizer trees (a sanitized library
# needs a sanitized program).
add_test(NAME client_library
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/client_library_test.sh ${CMAKE_BINARY_DIR} $<TARGET_FILE:asered>
          ${PROJECT_SOURCE_DIR} 197 "${ASE_SANITIZE}")
set_tests_properties(client_library PROPERTIES TIMEOUT ${T300} SKIP_RETURN_CODE 77
  ENVIRONMENT "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")

# The command line, end to end (exit codes, JSON document, error messages).
add_test(NAME cli_reduce_json
  COMMAND ${CMAKE_COMMAND} -DCLIENT=$<TARGET_FILE:ase-client> -DASERED=$<TARGET_FILE:asered>
          -DSRC=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.cmake)
set_tests_properties(cli_reduce_json PROPERTIES
  ENVIRONMENT "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")

add_test(NAME cli_ase_models
  COMMAND ${CMAKE_COMMAND} -DCLIENT=$<TARGET_FILE:ase-client> -DSRC=${PROJECT_SOURCE_DIR}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_ase_test.cmake)
set_tests_properties(cli_ase_models PROPERTIES
  ENVIRONMENT "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")
if(ASE_FUZZ)
  add_subdirectory(fuzz)
endif()

# Low-rank (sparse) reduction timings: a program, not a test.
add_executable(sparse_benchmark bench/sparse_benchmark.cpp)
target_link_libraries(sparse_benchmark PRIVATE ase_test_support)
ase_warnings(sparse_benchmark)

if(ASE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(ase_benchmark bench/benchmark_reduction.cpp)
  target_link_libraries(ase_benchmark PRIVATE ase_test_support benchmark::benchmark)
  add_executable(ase_tables bench/ase_tables.cpp)
  target_link_libraries(ase_tables PRIVATE ase_jobs)
  add_executable(synthesis_tables bench/synthesis_tables.cpp)
  target_link_libraries(synthesis_tables PRIVATE ase_jobs)
  ase_warnings(synthesis_tables)
  # SLICOT AB09AD side by side with the reduce job (tests/bench/compare_peers.sh
  # installs libslicot-dev): built only where SLICOT is installed.
  find_library(ASE_SLICOT_LIBRARY slicot)
  if(ASE_SLICOT_LIBRARY)
    add_executable(slicot_compare bench/slicot_compare.cpp)
    target_link_libraries(slicot_compare PRIVATE ase_jobs ${ASE_SLICOT_LIBRARY})
    target_include_directories(slicot_compare PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  endif()
  add_executable(service_benchmark bench/service_benchmark.cpp)
  target_link_libraries(service_benchmark PRIVATE ase_client)
  target_include_directories(service_benchmark PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(service_benchmark PRIVATE ASE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# A hostile client: its own participant and raw wire types generated from an
# unbounded copy of the IDL (not ase::Client), against a real asered process.
find_program(FASTDDSGEN fastddsgen REQUIRED)
set(HOSTILE_OUT ${CMAKE_CURRENT_BINARY_DIR}/hostile)
add_custom_command(
  OUTPUT ${HOSTILE_OUT}/ase.cxx ${HOSTILE_OUT}/asePubSubTypes.cxx ${HOSTILE_OUT}/ase.h ${HOSTILE_OUT}/asePubSubTypes.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${HOSTILE_OUT}
  COMMAND ${CMAKE_COMMAND} -DIN=${PROJECT_SOURCE_DIR}/idl/ase.idl -DOUT=${HOSTILE_OUT}/ase.idl
          -P ${CMAKE_CURRENT_SOURCE_DIR}/service/unbounded_idl.cmake
  # No TypeObjects: a peer announcing a TypeObject that differs from the
  # server's crashes Fast DDS 2.9 (idl/README.md, "Known limits").
  COMMAND ${FASTDDSGEN} -replace -d ${HOSTILE_OUT} ${HOSTILE_OUT}/ase.idl
  DEPENDS ${PROJECT_SOURCE_DIR}/idl/ase.idl ${CMAKE_CURRENT_SOURCE_DIR}/service/unbounded_idl.cmake
  COMMENT "fastddsgen (unbounded copy of ase.idl, for the hostile client)"
  VERBATIM)
add_executable(hostile_client service/hostile_client.cpp ${HOSTILE_OUT}/ase.cxx ${HOSTILE_OUT}/asePubSubTypes.cxx)
target_include_directories(hostile_client PRIVATE ${HOSTILE_OUT} ${CMAKE_CURRENT_SOURCE_DIR})
# fastddsgen preprocesses through a shared temporary file: never two at once.
add_dependencies(hostile_client ase_idl)
target_link_libraries(hostile_client PRIVATE fastrtps fastcdr GTest::gtest Threads::Threads)
add_test(NAME dds_hostile_client COMMAND hostile_client $<TARGET_FILE:asered> 160)
set_tests_properties(dds_hostile_client PROPERTIES TIMEOUT ${T600} RUN_SERIAL TRUE
  ENVIRONMENT "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")

# Figures of every job kind (ase-client plot, gnuplot): PNG, SVG, PDF files
# and the failure paths.
add_test(NAME plot_figures
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/plot_test.py $<TARGET_FILE:ase-client> ${PROJECT_SOURCE_DIR})
set_tests_properties(plot_figures PROPERTIES TIMEOUT ${T300}
  ENVIRONMENT "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")

# No option dropped silently, extensions mean formats, result follows a
# running job (domain 186).
add_test(NAME cli_options
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_options_test.py $<TARGET_FILE:asered> $<TARGET_FILE:ase-client>
          ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_options PROPERTIES TIMEOUT ${T300} RUN_SERIAL TRUE
  ENVIRONMENT "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")

# The result documents of every job kind against idl/result-schema.json.
add_test(NAME result_schema
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/service/result_schema_test.py $<TARGET_FILE:ase-client> ${PROJECT_SOURCE_DIR})
set_tests_properties(result_schema PROPERTIES TIMEOUT ${T300}
  ENVIRONMENT "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")

# Every command shown in README.md and docs/*.md exists (each option in the
# --help of its subcommand, or of asered), and every relative link leads to a
# file (and heading). Runs only --help: no DDS.
add_test(NAME docs_commands
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/docs/docs_commands_test.py $<TARGET_FILE:ase-client> $<TARGET_FILE:asered>
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(docs_commands PROPERTIES TIMEOUT ${T60} LABELS unit)
# The pages' <!-- docs-run --> blocks run as written (README's domain 5,
# used by no other test; loopback profile).
add_test(NAME docs_run
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/docs/docs_run_test.py ${CMAKE_BINARY_DIR})
set_tests_properties(docs_run PROPERTIES TIMEOUT 600 LABELS stress)

set_property(TEST dds_floods dds_isolation_packets security_processes crash_processes terminal_states
             restart_stress discovery_server dds_hostile_client
             APPEND PROPERTY LABELS stress)

# Envelope studies over three servers: points spread, a point server killed
# with kill -9 under a detached study, another analyst served meanwhile.
add_test(NAME study_processes
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/service/study_test.sh $<TARGET_FILE:asered> $<TARGET_FILE:ase-client>
          ${PROJECT_SOURCE_DIR})
set_tests_properties(study_processes PROPERTIES TIMEOUT ${T300} RUN_SERIAL TRUE
  ENVIRONMENT "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/fastdds-loopback.xml")
