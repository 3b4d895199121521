# Tracking speed (Google Benchmark) and the tracker-variant ablation tool.
if(NOT TARGET manitrack::tracking OR NOT TARGET manitrack::evaluation)
  message(STATUS "bench/tracking: skipped until manitrack::tracking and manitrack::evaluation exist")
  return()
endif()
add_executable(tracker-ablation ablation.cpp)
target_link_libraries(tracker-ablation PRIVATE manitrack::tracking manitrack::evaluation manitrack::data
  Boost::program_options)
