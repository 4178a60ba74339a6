# Pure statistics library: standard library only.
add_library(stats stats.cc)
target_include_directories(stats PUBLIC ${PROJECT_SOURCE_DIR}/services)
