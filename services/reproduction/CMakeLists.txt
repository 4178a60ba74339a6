# The paper's reproduction report and the experiment plots only the experiment tools draw: a
# library of the tools (clients/reproduce, tunebench), which no service links.
add_library(reproduction reproduction.cc curves.cc)
target_include_directories(reproduction PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(reproduction PUBLIC report bench stats jobspec)
