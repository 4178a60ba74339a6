# The dashboard executable and its web page. The charting library (uPlot, from npm) is vendored
# into the build tree by deploy/vendor-web.sh, never kept in the repository.
add_executable(dashboard_cli main.cc)
set_target_properties(dashboard_cli PROPERTIES OUTPUT_NAME dashboard)
target_link_libraries(dashboard_cli PRIVATE dashboard cli)

set(DASHBOARD_ASSETS ${CMAKE_BINARY_DIR}/share/nlpid-tuner/dashboard)
add_custom_command(
  OUTPUT ${DASHBOARD_ASSETS}/uPlot.iife.min.js ${DASHBOARD_ASSETS}/uPlot.min.css
  COMMAND bash ${PROJECT_SOURCE_DIR}/deploy/vendor-web.sh ${DASHBOARD_ASSETS}
  DEPENDS ${PROJECT_SOURCE_DIR}/deploy/vendor-web.sh
  COMMENT "Vendoring the dashboard's charting library")
set(DASHBOARD_WEB index.html dashboard.js dashboard.css)
set(DASHBOARD_WEB_OUT)
foreach(f ${DASHBOARD_WEB})
  add_custom_command(OUTPUT ${DASHBOARD_ASSETS}/${f}
                     COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/web/${f} ${DASHBOARD_ASSETS}/${f}
                     DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/${f})
  list(APPEND DASHBOARD_WEB_OUT ${DASHBOARD_ASSETS}/${f})
endforeach()
add_custom_target(dashboard_assets ALL DEPENDS ${DASHBOARD_ASSETS}/uPlot.iife.min.js ${DASHBOARD_WEB_OUT})
add_dependencies(dashboard_cli dashboard_assets)

# Installed beside the other executables; the page where dashboard looks by default
# (<bindir>/../share/nlpid-tuner/dashboard).
include(GNUInstallDirs)
install(TARGETS dashboard_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${DASHBOARD_ASSETS}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/nlpid-tuner/dashboard)
