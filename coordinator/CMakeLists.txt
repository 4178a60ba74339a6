add_executable(coordinator main.cc)
target_link_libraries(coordinator PRIVATE service_coordinator cli)
