# Every byte that crosses a process boundary or reaches disk is defined here.
find_package(Protobuf REQUIRED)
add_library(tuner_proto STATIC job.proto service.proto store.proto)
protobuf_generate(TARGET tuner_proto LANGUAGE cpp)
target_include_directories(tuner_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(tuner_proto PUBLIC protobuf::libprotobuf)
set_target_properties(tuner_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(tuner_proto PRIVATE -w)
# The exported controller (tunectl result --export, quadsim --export).
target_sources(tuner_proto PRIVATE export.proto)
protobuf_generate(TARGET tuner_proto LANGUAGE cpp PROTOS export.proto)
