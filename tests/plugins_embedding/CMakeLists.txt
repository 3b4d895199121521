# Tests of the embedding plugins (laplacian_eigenmaps, pca). The scikit-learn oracle runs
# through /usr/bin/python3 and the test fails when it is missing.
manitrack_add_test(test_plugins_embedding
  SOURCES test_laplacian_eigenmaps.cpp test_pca.cpp
  LIBRARIES laplacian_eigenmaps_impl pca_impl)
# The nm -D check reads the registered modules.
add_dependencies(test_plugins_embedding laplacian_eigenmaps pca)
