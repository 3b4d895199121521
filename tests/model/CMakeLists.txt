manitrack_add_test(test_model
  SOURCES test_model.cpp
  LIBRARIES manitrack::tracking manitrack::model)
# The model tests train with the real plugins through the registry (build tree).
add_dependencies(test_model laplacian_eigenmaps nadaraya_watson gaussian_kde random_walk)
