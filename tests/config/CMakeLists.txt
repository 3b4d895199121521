# Config composition tests. They use the registry's fixture plugins (tests/registry).
manitrack_add_test(test_config SOURCES test_config.cpp LIBRARIES manitrack::config manitrack::registry)
add_dependencies(test_config manitrack_test_fixtures)
target_compile_definitions(test_config PRIVATE MANITRACK_FIXTURE_DIR="${PROJECT_BINARY_DIR}/tests/fixtures")

# share/configs/*.ini against the real plugins of this build tree and
# against the engine's real [model]/[data]/[train]/[tracker] sections.
manitrack_add_test(test_share_configs SOURCES test_share_configs.cpp LIBRARIES manitrack::config manitrack::registry)
target_compile_definitions(test_share_configs PRIVATE MANITRACK_CONFIG_DIR="${PROJECT_SOURCE_DIR}/share/configs")
target_link_libraries(test_share_configs PRIVATE manitrack::tracking)
target_compile_definitions(test_share_configs PRIVATE MANITRACK_HAVE_TRACKING=1)
# The plugins the configs name must be built before the test runs.
add_dependencies(test_share_configs laplacian_eigenmaps nadaraya_watson gaussian_kde random_walk pca)
