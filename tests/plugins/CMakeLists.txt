# Tests of the plugins (plugins/): one folder per plugin, its tests linked against the plugin's
# static implementation library (no registry needed), one executable per plugin kind; helpers
# shared by several plugins' tests are in common/. The oracle test cases run the Python oracles
# of tests/oracles through /usr/bin/python3 (scipy, scikit-learn) and fail when it is missing.
# Density plugins (gaussian_kde, random_walk, motion_field).
manitrack_add_test(test_plugins_density
  SOURCES gaussian_kde/test_gaussian_kde.cpp random_walk/test_random_walk.cpp motion_field/test_motion_field.cpp
  LIBRARIES gaussian_kde_impl random_walk_impl motion_field_impl)
target_include_directories(test_plugins_density PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
# The nm -D check reads the registered modules.
add_dependencies(test_plugins_density gaussian_kde random_walk motion_field)

# Embedding plugins (laplacian_eigenmaps, pca).
manitrack_add_test(test_plugins_embedding
  SOURCES laplacian_eigenmaps/test_laplacian_eigenmaps.cpp pca/test_pca.cpp
  LIBRARIES laplacian_eigenmaps_impl pca_impl)
target_include_directories(test_plugins_embedding PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
add_dependencies(test_plugins_embedding laplacian_eigenmaps pca)

# Regression plugins (nadaraya_watson, rbf_regression).
manitrack_add_test(test_plugins_regression
  SOURCES nadaraya_watson/test_nadaraya_watson.cpp rbf_regression/test_rbf_regression.cpp
  LIBRARIES nadaraya_watson_impl rbf_regression_impl)
target_include_directories(test_plugins_regression PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)

# Every shipped plugin, loaded as a real shared library through the registry (the tests above
# link the static *_impl libraries): found, right kind, constructible from its declared
# defaults, fits, and its state survives save -> load in a fresh instance.
manitrack_add_test(test_plugins_registry SOURCES test_plugins_registry.cpp LIBRARIES manitrack::registry)
add_dependencies(test_plugins_registry laplacian_eigenmaps pca nadaraya_watson rbf_regression gaussian_kde random_walk)
