# libFuzzer targets (ASE_FUZZ: clang, in the address,undefined tree; see
# deploy/sanitize.sh and deploy/fuzz.sh). One per untrusted entry point; each
# has a seed corpus (corpus/<target>/, written by make_seeds) and a folder of
# inputs that once failed (regressions/<target>/). The ctest of a target runs
# every seed and every regression input once (-runs=0): a fixed finding that
# comes back fails the suite. Fuzzing for a time is deploy/fuzz.sh.
set(ASE_FUZZ_TARGETS wire_samples model_files mat_files journal)
foreach(t ${ASE_FUZZ_TARGETS})
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_include_directories(fuzz_${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(fuzz_${t} PRIVATE ase_server)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  add_test(NAME fuzz_${t}_inputs
    COMMAND fuzz_${t} -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
  set_tests_properties(fuzz_${t}_inputs PROPERTIES TIMEOUT ${T300} LABELS fuzz)
endforeach()

add_executable(make_seeds make_seeds.cpp)
target_link_libraries(make_seeds PRIVATE ase_server)
