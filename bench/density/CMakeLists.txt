# Gaussian KDE batch log-density speed and grid accuracy (issue 4, point 7: 400 queries x
# 5,000 training points in 2-D, target <= 0.2 ms on one core).
add_executable(bench_density bench_gaussian_kde.cpp)
target_link_libraries(bench_density PRIVATE gaussian_kde_impl benchmark::benchmark)
set_target_properties(bench_density PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)

# Real-data study (needs ../shared/data and the data library): LE on Bandai poses, then
# the KDE grid accuracy on that embedding. A plain timing app, not run by CTest.
add_executable(study_real_data study_real_data.cpp)
target_link_libraries(study_real_data PRIVATE gaussian_kde_impl laplacian_eigenmaps_impl manitrack_data)
set_target_properties(study_real_data PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
