# Pure simulation library: standard library only (no DDS, protobuf, logging or threads).
add_library(quadsim
  plant.cc
  trajectory.cc
  controller.cc
  tuning_space.cc
  scenario.cc
  evaluate.cc)
target_include_directories(quadsim PUBLIC ${PROJECT_SOURCE_DIR}/services)
