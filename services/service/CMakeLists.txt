# The coordinator and worker logic that the executables compose, one library per side so that each
# executable links only what it runs: the worker does not link the store (SQLite), the client
# neither store nor optimiser.
find_package(spdlog REQUIRED)
add_library(service_worker worker.cc)
target_include_directories(service_worker PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(service_worker PUBLIC transport jobspec tuning spdlog::spdlog Threads::Threads)
# Who evaluates what, with no DDS and no clock: the coordinator's dispatch rules, unit-tested
# with virtual time.
add_library(service_dispatch dispatcher.cc)
target_include_directories(service_dispatch PUBLIC ${PROJECT_SOURCE_DIR}/services)
# The coordinator's logic with no DDS, no store and no clock: events in, actions out, unit-tested
# with virtual time.
add_library(service_core core.cc)
target_link_libraries(service_core PUBLIC service_dispatch jobspec checkpoint tuning spdlog::spdlog)
# Its shell, the only side that holds the durable store.
# The shell's rules of time (intervals, results' linger), unit-tested in virtual time.
add_library(service_shell_rules shell_rules.cc)
target_include_directories(service_shell_rules PUBLIC ${PROJECT_SOURCE_DIR}/services)
add_library(service_coordinator coordinator.cc)
target_link_libraries(service_coordinator PUBLIC service_core service_shell_rules store transport report spdlog::spdlog Threads::Threads)
add_library(service_client client.cc)
target_include_directories(service_client PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(service_client PUBLIC transport spdlog::spdlog Threads::Threads)
# All of it, for the tools and tests that start or talk to every side.
add_library(service INTERFACE)
target_link_libraries(service INTERFACE service_coordinator service_worker service_client)
