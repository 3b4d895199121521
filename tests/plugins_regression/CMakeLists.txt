# Tests of the regression plugins, linked against their static implementation
# libraries (no registry needed). The oracle test cases call /usr/bin/python3.
manitrack_add_test(test_plugins_regression
  SOURCES test_nadaraya_watson.cpp test_rbf_regression.cpp
  LIBRARIES nadaraya_watson_impl rbf_regression_impl)
target_include_directories(test_plugins_regression PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
