# Pure optimiser library: standard library only (no DDS, protobuf, logging or threads). One class
# per algorithm (gwo, dgwoa, pso) behind algorithm.h, listed in registry.cc.
add_library(optim problem.cc algorithm.cc box.cc ranking.cc options.cc registry.cc gwo.cc dgwoa.cc pso.cc random.cc run.cc
  benchmarks.cc)
target_include_directories(optim PUBLIC ${PROJECT_SOURCE_DIR}/services)
