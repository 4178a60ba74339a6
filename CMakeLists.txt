cmake_minimum_required(VERSION 3.22)
project(nlpid_tuner VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

# Results must be the same bits on every x86-64 worker: no fused multiply-add contraction, no
# fast-math, and the baseline instruction set. The simulation kernel adds an AVX2 build of itself
# that is selected at run time and computes the same operations in the same order.
add_compile_options(-Wall -Wextra -Wno-psabi -ffp-contract=off -fno-fast-math -fno-math-errno)

option(TUNER_BUILD_TESTS "Build the unit and integration tests" ON)
option(TUNER_BUILD_BENCHMARKS "Build the Google Benchmark executables" ON)
option(TUNER_BUILD_SERVICE "Build the DDS service (coordinator, worker, tunectl)" ON)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(idl)
add_subdirectory(services/quadsim)
add_subdirectory(services/optim)
add_subdirectory(services/parallel)
add_subdirectory(services/tuning)
add_subdirectory(services/jobspec)
add_subdirectory(services/report)
add_subdirectory(clients)

if(TUNER_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

if(TUNER_BUILD_SERVICE)
  add_subdirectory(services/transport)
  add_subdirectory(services/store)
  add_subdirectory(services/service)
  add_subdirectory(services/cli)
  add_subdirectory(coordinator)
  add_subdirectory(worker)
endif()

if(TUNER_BUILD_SERVICE)
  add_subdirectory(services/dashboard)
endif()
