# Laplacian Eigenmaps fit speed (issue 4, point 1: 10,000 poses x 60 dims <= 5 s, one core).
add_executable(bench_embedding bench_laplacian_eigenmaps.cpp)
target_link_libraries(bench_embedding PRIVATE laplacian_eigenmaps_impl benchmark::benchmark)
set_target_properties(bench_embedding PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
