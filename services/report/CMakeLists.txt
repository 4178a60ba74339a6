add_library(report report.cc svg_plot.cc stability_report.cc plots.cc export.cc reproduction.cc job_text.cc)
target_include_directories(report PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(report PUBLIC quadsim stability tuner_proto bench stats jobspec)
