# Regression plugins: batch prediction speed (Google Benchmark) and an accuracy/cost
# study of the LOO approximations and the evaluation modes (a plain timing app).
set(_regression_test_dir ${PROJECT_SOURCE_DIR}/tests/plugins/common)

add_executable(bench_regression bench_regression.cpp)
target_include_directories(bench_regression PRIVATE ${_regression_test_dir})
target_link_libraries(bench_regression PRIVATE nadaraya_watson_impl rbf_regression_impl benchmark::benchmark)
set_target_properties(bench_regression PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)

add_executable(regression_study regression_study.cpp)
target_include_directories(regression_study PRIVATE ${_regression_test_dir})
target_link_libraries(regression_study PRIVATE nadaraya_watson_impl rbf_regression_impl)
set_target_properties(regression_study PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)

# Real-data study: needs the data library and the Laplacian Eigenmaps plugin's class.
add_executable(regression_real_study regression_real_study.cpp)
target_link_libraries(regression_real_study PRIVATE nadaraya_watson_impl laplacian_eigenmaps_impl manitrack::data)
set_target_properties(regression_real_study PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
