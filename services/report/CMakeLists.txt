add_library(report report.cc svg_plot.cc stability_report.cc plots.cc export.cc reproduction.cc job_text.cc
            job_metrics.cc)
target_include_directories(report PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(report PUBLIC quadsim stability tuning tuner_proto bench stats jobspec)
