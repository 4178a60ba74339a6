# libFuzzer targets (docs/testing.md), built with -DTUNER_FUZZ=ON and clang; every library of
# the tree is instrumented and runs under AddressSanitizer and UndefinedBehaviorSanitizer.
# tests/fuzz/run.sh writes the seed corpora and runs them.
function(tuner_fuzzer name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE ${TUNER_FUZZ_LIBS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(fuzzers ${name})
endfunction()

add_custom_target(fuzzers)
set(TUNER_FUZZ_LIBS jobspec tuning checkpoint)
tuner_fuzzer(fuzz_job_text job_text_fuzz.cc)
tuner_fuzzer(fuzz_job_spec_sample job_spec_sample_fuzz.cc)
tuner_fuzzer(fuzz_scenario_text scenario_text_fuzz.cc)
tuner_fuzzer(fuzz_optimizer_state optimizer_state_fuzz.cc)
set(TUNER_FUZZ_LIBS transport_fuzz)
tuner_fuzzer(fuzz_dds_sample dds_sample_fuzz.cc)

add_executable(fuzz_seeds seeds.cc)
target_link_libraries(fuzz_seeds PRIVATE jobspec checkpoint transport_fuzz)
add_dependencies(fuzzers fuzz_seeds)

# A short run of every target (the smoke run of .ci/run): `ctest --test-dir build-fuzz -L fuzz`.
add_test(NAME Fuzz.SmokeRunOfEveryTarget
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run.sh ${CMAKE_BINARY_DIR} 20000)
set_tests_properties(Fuzz.SmokeRunOfEveryTarget PROPERTIES TIMEOUT 1800 LABELS fuzz)
