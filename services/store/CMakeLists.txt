# The coordinator's durable job store (SQLite).
find_package(SQLite3 REQUIRED)
add_library(store job_store.cc)
target_include_directories(store PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(store PRIVATE SQLite::SQLite3 PUBLIC tuner_proto)
