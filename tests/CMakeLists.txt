include(GoogleTest)

# `unit_tests` builds only the unit tests, and `ctest -L unit` runs only them (the sanitizer
# build, docs/testing.md).
add_custom_target(unit_tests)
function(tuner_unit_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest_main ${TUNER_TEST_LIBS})
  target_compile_definitions(${name} PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
  add_dependencies(unit_tests ${name})
endfunction()

set(TUNER_TEST_LIBS quadsim)
tuner_unit_test(quadsim_test
  unit/quadsim/detmath_test.cc
  unit/quadsim/plant_test.cc
  unit/quadsim/controller_test.cc
  unit/quadsim/evaluate_test.cc
  unit/quadsim/metric_parts_test.cc
  unit/quadsim/dynamics_test.cc
  unit/quadsim/frames_test.cc)

set(TUNER_TEST_LIBS stability)
tuner_unit_test(stability_test unit/stability/stability_test.cc)

# The margins flown: 100-s simulations, so not a unit test (and not under the sanitizers).
add_executable(margins_sim_test unit/stability/margins_sim_test.cc)
target_link_libraries(margins_sim_test PRIVATE GTest::gtest_main stability)
target_compile_definitions(margins_sim_test PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(margins_sim_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 600)

set(TUNER_TEST_LIBS optim parallel jobspec checkpoint)
tuner_unit_test(optim_test unit/optim/optimizer_test.cc unit/optim/algorithm_contract_test.cc unit/optim/cmaes_test.cc
  unit/optim/random_test.cc)

set(TUNER_TEST_LIBS jobspec)
tuner_unit_test(jobspec_test unit/jobspec/jobspec_test.cc)
tuner_unit_test(tuning_test unit/tuning/tuning_test.cc unit/tuning/fingerprint_test.cc unit/tuning/uncertainty_test.cc)

if(TUNER_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(sim_bench bench/sim_bench.cc)
  target_link_libraries(sim_bench PRIVATE quadsim benchmark::benchmark)
  target_compile_definitions(sim_bench PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

if(TUNER_BUILD_SERVICE)
  # Real coordinator and worker processes over DDS on loopback; each test on its own domain.
  # 221 jobs from three clients on 16 workers, each equal to its solo run.
  add_executable(load_test load/load_test.cc)
  target_link_libraries(load_test PRIVATE GTest::gtest_main service cli)
  target_compile_definitions(load_test PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             TUNER_BINARY_DIR="${CMAKE_BINARY_DIR}")
  add_dependencies(load_test coordinator worker)
  gtest_discover_tests(load_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 LABELS load)

  add_executable(service_integration_test integration/service_test.cc)
  target_link_libraries(service_integration_test PRIVATE GTest::gtest_main service cli)
  target_compile_definitions(service_integration_test PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             TUNER_BINARY_DIR="${CMAKE_BINARY_DIR}")
  add_dependencies(service_integration_test coordinator worker tunectl quadsim_cli)
  gtest_discover_tests(service_integration_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS integration)
endif()

if(TUNER_BUILD_SERVICE AND TUNER_BUILD_BENCHMARKS)
  # Tuned over drawn plants against tuned on the nominal one (docs/results.md).
  add_executable(robust_study bench/robust_study.cc)
  target_link_libraries(robust_study PRIVATE tuning jobspec bench parallel report stats CLI11::CLI11)
  target_compile_definitions(robust_study PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_executable(service_bench bench/service_bench.cc)
  target_link_libraries(service_bench PRIVATE service cli)
  target_compile_definitions(service_bench PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             TUNER_BINARY_DIR="${CMAKE_BINARY_DIR}")
  add_dependencies(service_bench coordinator worker)
endif()

if(TUNER_BUILD_SERVICE)
  # Several hosts in network namespaces (needs root; skipped otherwise).
  add_test(NAME MultiHost.NamespacesDiscoverAndAgree
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/multihost_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
  set_tests_properties(MultiHost.NamespacesDiscoverAndAgree PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS integration)
endif()

if(TUNER_BUILD_SERVICE)
  set(TUNER_TEST_LIBS store Threads::Threads)
  tuner_unit_test(store_test unit/store/job_store_test.cc)
endif()

if(TUNER_BUILD_SERVICE)
  set(TUNER_TEST_LIBS service_dispatch)
  tuner_unit_test(dispatcher_test unit/service/dispatcher_test.cc)
  set(TUNER_TEST_LIBS service_shell_rules)
  tuner_unit_test(shell_rules_test unit/service/shell_rules_test.cc)
  set(TUNER_TEST_LIBS service_core report)
  tuner_unit_test(job_flow_test unit/service/job_flow_test.cc)
endif()

if(TUNER_BUILD_SERVICE)
  set(TUNER_TEST_LIBS transport cli)
  tuner_unit_test(transport_test unit/transport/bus_test.cc)
endif()

if(TUNER_BUILD_SERVICE)
  # DDS Security per role, network faults and the installed package, each on hosts in network
  # namespaces (need root; skipped otherwise). secure_probe tries one action with given credentials.
  add_executable(secure_probe integration/secure_probe.cc)
  target_link_libraries(secure_probe PRIVATE transport cli)
endif()

if(TUNER_BUILD_SERVICE)
  add_test(NAME Secure.RolesCertificatesAndIdenticalResults
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/secure_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
  set_tests_properties(Secure.RolesCertificatesAndIdenticalResults PROPERTIES
                       SKIP_RETURN_CODE 77 TIMEOUT 240 LABELS "integration;security;netns")
endif()

if(TUNER_BUILD_SERVICE)
  add_test(NAME NetFault.LinkDownCutOffAndLostCoordinator
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/netfault_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
  set_tests_properties(NetFault.LinkDownCutOffAndLostCoordinator PROPERTIES
                       SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS "integration;netns;faults")
endif()

if(TUNER_BUILD_SERVICE)
  add_test(NAME SplitBrain.TheYoungerStepsDownAndNoStoreRevivesACancelledJob
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/splitbrain_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
  set_tests_properties(SplitBrain.TheYoungerStepsDownAndNoStoreRevivesACancelledJob PROPERTIES
                       SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS "integration;netns;faults")
endif()

if(TUNER_BUILD_SERVICE)
  add_test(NAME Package.DebAndInstallRunASecuredJob
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/package_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
  set_tests_properties(Package.DebAndInstallRunASecuredJob PROPERTIES
                       SKIP_RETURN_CODE 77 TIMEOUT 240 LABELS "integration;netns;package")
endif()

add_test(NAME Units.VerifyAndExposureAtMost3
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/units_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(Units.VerifyAndExposureAtMost3 PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60 LABELS deploy)

# deploy/reproduce.sh end to end at a toy budget: every experiment, resumed, and regenerated from data.
add_test(NAME Reproduction.PipelineRunsResumesAndRegenerates
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/reproduce_test.sh ${PROJECT_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(Reproduction.PipelineRunsResumesAndRegenerates PROPERTIES TIMEOUT 600 LABELS deploy)

# The published figures, recomputed to the last bit (about a minute on two cores: not a unit test,
# and not run under the sanitizers).
add_executable(golden_test golden/golden_test.cc)
target_link_libraries(golden_test PRIVATE GTest::gtest_main jobspec tuning parallel bench optim)
target_compile_definitions(golden_test PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(golden_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS golden TIMEOUT 900)

set(TUNER_TEST_LIBS stats)
tuner_unit_test(stats_test unit/stats/stats_test.cc)
set(TUNER_TEST_LIBS Threads::Threads)
tuner_unit_test(task_queue_test unit/common/task_queue_test.cc)
target_include_directories(task_queue_test PRIVATE ${PROJECT_SOURCE_DIR}/services)
tuner_unit_test(common_test unit/common/common_test.cc)
target_include_directories(common_test PRIVATE ${PROJECT_SOURCE_DIR}/services)

set(TUNER_TEST_LIBS bench)
tuner_unit_test(bench_test unit/bench/experiment_test.cc)
set(TUNER_TEST_LIBS bench_cases report)
tuner_unit_test(bench_cases_test unit/bench/cases_test.cc)
set(TUNER_TEST_LIBS report)
tuner_unit_test(report_test unit/report/report_test.cc)
tuner_unit_test(job_text_test unit/report/job_text_test.cc)
set(TUNER_TEST_LIBS reproduction)
tuner_unit_test(reproduction_test unit/reproduction/reproduction_test.cc unit/reproduction/curves_test.cc)

if(TUNER_BUILD_SERVICE)
  # The dashboard in a real headless Chromium, and tunectl with and without a terminal.
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(HTTPLIB_TEST REQUIRED IMPORTED_TARGET cpp-httplib)
  add_executable(dashboard_browser_test integration/dashboard_browser_test.cc)
  target_link_libraries(dashboard_browser_test PRIVATE GTest::gtest_main service cli PkgConfig::HTTPLIB_TEST)
  target_compile_definitions(dashboard_browser_test PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             TUNER_BINARY_DIR="${CMAKE_BINARY_DIR}")
  add_dependencies(dashboard_browser_test coordinator worker dashboard_cli)
  gtest_discover_tests(dashboard_browser_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS integration)

  add_executable(tunectl_cli_test integration/tunectl_cli_test.cc)
  target_link_libraries(tunectl_cli_test PRIVATE GTest::gtest_main service cli util)
  target_compile_definitions(tunectl_cli_test PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             TUNER_BINARY_DIR="${CMAKE_BINARY_DIR}")
  add_dependencies(tunectl_cli_test coordinator worker tunectl quadsim_cli dashboard_cli)
  gtest_discover_tests(tunectl_cli_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS integration)

  set(TUNER_TEST_LIBS cli)
  tuner_unit_test(terminal_progress_test unit/cli/terminal_progress_test.cc)
  tuner_unit_test(process_test unit/cli/process_test.cc)
  tuner_unit_test(local_system_test unit/cli/local_system_test.cc)
  set(TUNER_TEST_LIBS dashboard)
  tuner_unit_test(dashboard_test unit/dashboard/model_test.cc)
endif()

set(TUNER_TEST_LIBS quadsim nlpid_cascade_c)
tuner_unit_test(controller_c_test unit/controller_c/controller_c_test.cc)

if(TUNER_BUILD_SERVICE AND TUNER_BUILD_BENCHMARKS)
  # Efficiency and bytes per evaluation with 1-64 workers (tests/bench/scaling_bench.sh runs it
  # across network namespaces). The ctest entry is its small loopback form: 1 and 2 workers,
  # 1-ms benchmark evaluations, and the same bits from both.
  add_executable(scaling_bench bench/scaling_bench.cc)
  target_link_libraries(scaling_bench PRIVATE service cli)
  target_compile_definitions(scaling_bench PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             TUNER_BINARY_DIR="${CMAKE_BINARY_DIR}")
  add_dependencies(scaling_bench coordinator worker)
  add_test(NAME Scaling.LoopbackOneAndTwoWorkersAgree
           COMMAND scaling_bench --bin ${CMAKE_BINARY_DIR}/bin --loopback --workers 1,2 --populations 32
                   --generations 3 --sleep-ms 1 --even-split)
  set_tests_properties(Scaling.LoopbackOneAndTwoWorkersAgree PROPERTIES TIMEOUT 120 LABELS integration)
endif()
