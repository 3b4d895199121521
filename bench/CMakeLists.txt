# Google Benchmark suites; one folder per suite.
find_package(benchmark REQUIRED)
# One suite per folder.
add_subdirectory(data)
add_subdirectory(density)
add_subdirectory(embedding)
add_subdirectory(model)
add_subdirectory(regression)
add_subdirectory(tracking)
