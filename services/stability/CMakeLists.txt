# Closed-loop stability analysis (pure: the simulation library and Eigen, which does the linear
# algebra: the Jacobian's eigenvalues and the companion matrices' roots).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
add_library(stability stability.cc margins.cc closed_loop.cc)
target_include_directories(stability PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(stability PUBLIC quadsim Eigen3::Eigen)
