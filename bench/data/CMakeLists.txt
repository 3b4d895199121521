# Data side: BVH parsing, fold loading (FK + encoding + sensors), pose decoding.
add_executable(bench_data bench_data.cpp)
target_link_libraries(bench_data PRIVATE manitrack::data benchmark::benchmark)
set_target_properties(bench_data PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
