# Tracking speed (Google Benchmark) and the tracker-variant ablation tool.
add_executable(tracker-ablation ablation.cpp)
target_link_libraries(tracker-ablation PRIVATE manitrack::tracking manitrack::evaluation manitrack::data
  Boost::program_options)

add_executable(bench_tracking bench_tracking.cpp)
target_link_libraries(bench_tracking PRIVATE manitrack::tracking benchmark::benchmark)
set_target_properties(bench_tracking PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
