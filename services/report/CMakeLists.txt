add_library(report report.cc svg_plot.cc plots.cc export.cc)
target_include_directories(report PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(report PUBLIC quadsim tuner_proto)
