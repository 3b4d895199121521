manitrack_add_test(test_report
  SOURCES test_report.cpp
  LIBRARIES manitrack::report manitrack::tracking manitrack::model manitrack::data)
add_dependencies(test_report manitrack-report manitrack-bvh manitrack-track manitrack-train manitrack-synth)
# The report in headless Chromium (skipped, exit 77, without Chromium, Node or the data).
add_test(NAME report_browser COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(report_browser PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900)
