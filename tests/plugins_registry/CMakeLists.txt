# Every shipped plugin, loaded as a real shared library through the registry (the plugin
# tests elsewhere link the static *_impl libraries): found, right kind, constructible from
# its declared defaults, fits, and its state survives save -> load in a fresh instance.
manitrack_add_test(test_plugins_registry SOURCES test_plugins_registry.cpp LIBRARIES manitrack::registry)
add_dependencies(test_plugins_registry laplacian_eigenmaps pca nadaraya_watson rbf_regression gaussian_kde random_walk)
