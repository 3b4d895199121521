# The engine's sections (engine/schema): share/configs/*.ini against the real
# [model]/[data]/[train]/[tracker] sections and the real plugins of this build tree.
manitrack_add_test(test_share_configs SOURCES test_share_configs.cpp LIBRARIES manitrack::schema)
target_compile_definitions(test_share_configs PRIVATE MANITRACK_CONFIG_DIR="${PROJECT_SOURCE_DIR}/share/configs")
# The plugins the configs name must be built before the test runs.
add_dependencies(test_share_configs laplacian_eigenmaps nadaraya_watson gaussian_kde random_walk pca)
