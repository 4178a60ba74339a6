add_executable(quadsim_cli quadsim/main.cc)
set_target_properties(quadsim_cli PROPERTIES OUTPUT_NAME quadsim)
target_link_libraries(quadsim_cli PRIVATE jobspec report CLI11::CLI11)

add_executable(tunebench tunebench/main.cc)
target_link_libraries(tunebench PRIVATE jobspec report parallel CLI11::CLI11)

add_executable(reproduce reproduce/main.cc)
target_link_libraries(reproduce PRIVATE reproduction CLI11::CLI11)

if(TUNER_BUILD_SERVICE)
  add_executable(tunectl tunectl/main.cc)
  target_link_libraries(tunectl PRIVATE service cli jobspec report)
endif()
target_link_libraries(tunebench PRIVATE bench_cases)

if(TUNER_BUILD_SERVICE)
  add_subdirectory(dashboard)
endif()
target_compile_definitions(quadsim_cli PRIVATE TUNER_VERSION="${PROJECT_VERSION}")
