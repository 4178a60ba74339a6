# In-process parallel evaluation (threads), kept out of the pure optimiser library.
add_library(parallel thread_pool_evaluator.cc)
target_include_directories(parallel PUBLIC ${PROJECT_SOURCE_DIR}/services)
target_link_libraries(parallel PUBLIC optim Threads::Threads)
