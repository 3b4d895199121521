# End-to-end test of the SDK package: install the SDK component of this build to a
# temporary prefix, configure and build sdk/examples/pca_embedder out of tree against it
# (find_package(manitrack-sdk) only), then load the result through the registry.
add_executable(test_sdk_example_load test_sdk_example_load.cpp)
target_link_libraries(test_sdk_example_load PRIVATE manitrack_catch_main manitrack::registry)
set_target_properties(test_sdk_example_load PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)

find_program(MANITRACK_CCACHE ccache)
add_test(NAME sdk_example
  COMMAND ${CMAKE_COMMAND}
    -DMANITRACK_BUILD_DIR=${PROJECT_BINARY_DIR}
    -DEXAMPLE_SOURCE_DIR=${PROJECT_SOURCE_DIR}/sdk/examples/pca_embedder
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work
    -DGENERATOR=${CMAKE_GENERATOR}
    -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
    -DCOMPILER_LAUNCHER=${MANITRACK_CCACHE}
    -DLOADER=$<TARGET_FILE:test_sdk_example_load>
    -DLISTER=$<TARGET_FILE:manitrack-plugins>
    -DCHECKER=$<TARGET_FILE:manitrack-plugin-check>
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_example.cmake)
# Cold builds of the example take ~10 s in Release, minutes under ASan on a loaded machine.
set_tests_properties(sdk_example PROPERTIES TIMEOUT 900)
# The SDK library, the loader, the lister and the checker must exist before the test runs.
add_dependencies(test_sdk_example_load manitrack_sdk manitrack-plugins manitrack-plugin-check)
