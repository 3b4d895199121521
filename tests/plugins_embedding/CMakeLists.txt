# Tests of the embedding plugins (laplacian_eigenmaps, pca). The scikit-learn oracle runs
# through /usr/bin/python3 and the test fails when it is missing.
set(_sources test_laplacian_eigenmaps.cpp)
set(_libs laplacian_eigenmaps_impl)
if(TARGET pca_impl)
  list(APPEND _sources test_pca.cpp)
  list(APPEND _libs pca_impl)
endif()
manitrack_add_test(test_plugins_embedding SOURCES ${_sources} LIBRARIES ${_libs})
# The nm -D check reads the registered modules.
add_dependencies(test_plugins_embedding laplacian_eigenmaps pca)
