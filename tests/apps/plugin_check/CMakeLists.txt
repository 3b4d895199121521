# manitrack-plugin-check (apps/plugin_check) on every built-in plugin, on a fixture with known
# defects (it must find exactly those), and on a library the registry refuses.
# The built-in plugins (plugins/CMakeLists.txt lists the same folders).
foreach(_plugin IN ITEMS gaussian_kde laplacian_eigenmaps motion_field nadaraya_watson pca random_walk rbf_regression)
  add_test(NAME plugin_check_${_plugin} COMMAND manitrack-plugin-check $<TARGET_FILE:${_plugin}>)
  # Fits, refits and thread runs at N = 3000: seconds each in Release, longer under ASan.
  set_tests_properties(plugin_check_${_plugin} PROPERTIES TIMEOUT 900)
endforeach()

manitrack_add_plugin(sloppy_regressor SOURCES fixtures/sloppy_regressor.cpp
  OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests/fixtures/plugin_check NO_INSTALL)
add_test(NAME plugin_check_finds_defects
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/expect_failures.sh $<TARGET_FILE:manitrack-plugin-check>
    $<TARGET_FILE:sloppy_regressor> deterministic nan_input save_load)

# tests/registry's fixture (defined later in the configure run; the generator expression resolves it).
add_test(NAME plugin_check_refuses_bad_abi COMMAND manitrack-plugin-check $<TARGET_FILE:fixture_bad_abi>)
set_tests_properties(plugin_check_refuses_bad_abi PROPERTIES
  PASS_REGULAR_EXPRESSION "the registry refuses this library: it was built against SDK ABI version 999")
