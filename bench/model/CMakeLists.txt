# Model loading (issue 12 point 6): reading a model file and restoring its estimator.
add_executable(bench_model_load bench_model_load.cpp)
target_link_libraries(bench_model_load PRIVATE manitrack::app manitrack::tracking manitrack::baselines manitrack::registry
  benchmark::benchmark)
set_target_properties(bench_model_load PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
