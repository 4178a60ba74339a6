# The live dashboard: a read-only DDS participant and a web server (cpp-httplib from Debian).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_library(dashboard model.cc monitor.cc server.cc)
target_include_directories(dashboard PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(dashboard PUBLIC transport jobspec tuning report PRIVATE PkgConfig::HTTPLIB Threads::Threads)
