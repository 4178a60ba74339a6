# Job-spec parsing and validation: protobuf text format -> the pure libraries' types.
add_library(jobspec scenario.cc job.cc)
target_include_directories(jobspec PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(jobspec PUBLIC quadsim optim tuning tuner_proto)
