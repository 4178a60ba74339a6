# Pure optimiser library: the standard library and Eigen (CMA-ES's covariance and its
# eigendecomposition) only; no DDS, protobuf, logging or threads. One class
# per algorithm (gwo, dgwoa, pso, cmaes) behind algorithm.h, listed in registry.cc.
add_library(optim problem.cc algorithm.cc box.cc ranking.cc options.cc registry.cc gwo.cc dgwoa.cc pso.cc cmaes.cc random.cc run.cc
  benchmarks.cc)
target_include_directories(optim PUBLIC ${PROJECT_SOURCE_DIR}/services)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
target_link_libraries(optim PUBLIC Eigen3::Eigen)
