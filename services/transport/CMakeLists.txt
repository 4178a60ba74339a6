# The only code that includes dds/dds.h: RAII over the Cyclone C API and the topic types.
find_package(CycloneDDS REQUIRED)
idlc_generate(TARGET tuner_idl FILES ${PROJECT_SOURCE_DIR}/idl/tuning.idl)
add_library(transport bus.cc)
target_include_directories(transport PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(transport PRIVATE tuner_idl PUBLIC CycloneDDS::ddsc tuner_proto)

# The sample decoder of the fuzz build (tests/fuzz), over every type in the generated header.
if(TUNER_FUZZ)
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/idl_types.cmake [=[
file(STRINGS ${HEADER} lines REGEX "^extern const dds_topic_descriptor_t [A-Za-z0-9_]+_desc;")
set(out "")
foreach(line IN LISTS lines)
  string(REGEX REPLACE "^extern const dds_topic_descriptor_t ([A-Za-z0-9_]+)_desc;.*" "TUNER_IDL_TYPE(\\1)\n" type "${line}")
  string(APPEND out "${type}")
endforeach()
if(out STREQUAL "")
  message(FATAL_ERROR "no topic descriptor found in ${HEADER}")
endif()
file(WRITE ${OUT} "${out}")
]=])
  add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/idl_types.inc
    COMMAND ${CMAKE_COMMAND} -DHEADER=${CMAKE_CURRENT_BINARY_DIR}/tuning.h -DOUT=${CMAKE_CURRENT_BINARY_DIR}/idl_types.inc
            -P ${CMAKE_CURRENT_BINARY_DIR}/idl_types.cmake
    DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/tuning.h)
  add_library(transport_fuzz STATIC sample_decode.cc ${CMAKE_CURRENT_BINARY_DIR}/idl_types.inc)
  target_include_directories(transport_fuzz PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
  target_link_libraries(transport_fuzz PRIVATE tuner_idl PUBLIC CycloneDDS::ddsc)
endif()
