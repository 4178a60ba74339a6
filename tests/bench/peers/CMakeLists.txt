# The peer-comparison bench (run.sh): off by default (TUNER_BUILD_PEERS). peer_score needs only the
# project's libraries; peer_pagmo is built when pagmo2 is found (Debian: libpagmo-dev), so the
# main build never depends on pagmo.
add_executable(peer_score peer_score.cc)
target_link_libraries(peer_score PRIVATE jobspec tuning parallel CLI11::CLI11)
target_include_directories(peer_score PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

find_package(Pagmo CONFIG QUIET)
if(Pagmo_FOUND)
  add_executable(peer_pagmo peer_pagmo.cc)
  target_link_libraries(peer_pagmo PRIVATE Pagmo::pagmo jobspec tuning parallel CLI11::CLI11)
  target_include_directories(peer_pagmo PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # pagmo's thread_bfe runs on TBB; with its headers the bench caps TBB at --threads.
  find_package(TBB CONFIG QUIET)
  if(TBB_FOUND)
    target_link_libraries(peer_pagmo PRIVATE TBB::tbb)
    target_compile_definitions(peer_pagmo PRIVATE PEERS_HAVE_TBB)
  endif()
  message(STATUS "peers bench: pagmo ${Pagmo_VERSION} found, building peer_pagmo")
else()
  message(STATUS "peers bench: pagmo not found, peer_pagmo is not built (apt-get install libpagmo-dev)")
endif()
