# Shared command-line plumbing of the service executables; embeds the loopback profile.
file(READ ${PROJECT_SOURCE_DIR}/deploy/cyclonedds-loopback.xml TUNER_LOOPBACK_XML)
string(REGEX REPLACE "<!--[^>]*-->" "" TUNER_LOOPBACK_XML "${TUNER_LOOPBACK_XML}")
string(REGEX REPLACE "<\\?xml[^>]*>" "" TUNER_LOOPBACK_XML "${TUNER_LOOPBACK_XML}")
string(REGEX REPLACE "[\r\n]+ *" "" TUNER_LOOPBACK_XML "${TUNER_LOOPBACK_XML}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/gen/cli/loopback_profile.h.in
     "#pragma once\nstatic const char kLoopbackProfileXml[] = R\"xml(@TUNER_LOOPBACK_XML@)xml\";\n")
configure_file(${CMAKE_CURRENT_BINARY_DIR}/gen/cli/loopback_profile.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/gen/cli/loopback_profile.h @ONLY)
add_library(cli dds_options.cc)
target_include_directories(cli PUBLIC ${PROJECT_SOURCE_DIR}/services PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/gen)
find_package(spdlog REQUIRED)
target_link_libraries(cli PUBLIC transport CLI11::CLI11 PRIVATE spdlog::spdlog Threads::Threads)
target_compile_definitions(cli PUBLIC TUNER_VERSION="${PROJECT_VERSION}")
target_sources(cli PRIVATE terminal_progress.cc process.cc local_system.cc)
