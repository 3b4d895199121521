# Config composition tests. They use the registry's fixture plugins (tests/registry).
manitrack_add_test(test_config SOURCES test_config.cpp LIBRARIES manitrack::config manitrack::registry)
add_dependencies(test_config manitrack_test_fixtures)
target_compile_definitions(test_config PRIVATE MANITRACK_FIXTURE_DIR="${PROJECT_BINARY_DIR}/tests/fixtures")
