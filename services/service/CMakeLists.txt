# The coordinator and worker logic that the executables compose.
find_package(spdlog REQUIRED)
add_library(service coordinator.cc worker.cc convert.cc client.cc)
target_include_directories(service PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(service PUBLIC transport store jobspec report tuning spdlog::spdlog Threads::Threads)
