# The tuning problem: the simulation library seen through the optimiser's problem interface.
add_library(tuning objective.cc tuning_problem.cc fingerprint.cc uncertainty.cc)
target_include_directories(tuning PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(tuning PUBLIC quadsim optim stability)
