# The optimiser-state codec: the store's checkpoints.
add_library(checkpoint checkpoint.cc)
target_include_directories(checkpoint PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(checkpoint PUBLIC optim tuner_proto)
