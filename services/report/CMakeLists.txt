# What a result is shown as: tables, JSON, exports, the flight plots and the job metrics. The
# service links it; the paper's reproduction (services/reproduction) builds on it, never the reverse.
add_library(report report.cc svg_plot.cc stability_report.cc plots.cc export.cc job_text.cc job_metrics.cc)
target_include_directories(report PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(report PUBLIC quadsim stability tuning tuner_proto jobspec)
