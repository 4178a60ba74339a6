add_executable(worker main.cc)
target_link_libraries(worker PRIVATE service_worker cli)
