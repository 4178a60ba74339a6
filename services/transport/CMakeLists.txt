# The only code that includes dds/dds.h: RAII over the Cyclone C API and the topic types.
find_package(CycloneDDS REQUIRED)
idlc_generate(TARGET tuner_idl FILES ${PROJECT_SOURCE_DIR}/idl/tuning.idl)
add_library(transport bus.cc)
target_include_directories(transport PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(transport PRIVATE tuner_idl PUBLIC CycloneDDS::ddsc)
