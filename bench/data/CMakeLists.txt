# Data side: BVH parsing, fold loading (FK + encoding + sensors), pose decoding.
add_executable(bench_data bench_data.cpp)
target_link_libraries(bench_data PRIVATE manitrack::data benchmark::benchmark)
set_target_properties(bench_data PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)

# Plain app: nearest-neighbour cross-check against the reference figures of docs/results.md section 1.
find_package(nanoflann REQUIRED)
add_executable(data_check data_check.cpp)
target_link_libraries(data_check PRIVATE manitrack::data nanoflann::nanoflann)
set_target_properties(data_check PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
