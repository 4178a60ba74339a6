# Pure optimiser library: standard library only (no DDS, protobuf, logging or threads).
add_library(optim optimizer.cc random.cc run.cc benchmarks.cc)
target_include_directories(optim PUBLIC ${PROJECT_SOURCE_DIR}/services)
