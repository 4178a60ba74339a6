# Experiments over seeds and their statistics (pure: optim and stats only).
add_library(bench experiment.cc)
target_include_directories(bench PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(bench PUBLIC optim stats)
