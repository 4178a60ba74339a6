# Experiments over seeds and their statistics (pure: optim and stats only).
add_library(bench experiment.cc)
target_include_directories(bench PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(bench PUBLIC optim stats)

# What tunebench runs, from its command line: problems, variants and evaluators.
add_library(bench_cases cases.cc)
target_link_libraries(bench_cases PUBLIC bench tuning jobspec PRIVATE parallel report reproduction)
