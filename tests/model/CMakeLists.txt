manitrack_add_test(test_model
  SOURCES test_model.cpp
  LIBRARIES manitrack::tracking manitrack::model)
# The model tests train with the real plugins through the registry (build tree).
add_dependencies(test_model laplacian_eigenmaps nadaraya_watson gaussian_kde random_walk)

manitrack_add_test(test_sensor_fit_estimator
  SOURCES test_sensor_fit_estimator.cpp
  LIBRARIES manitrack::model manitrack::baselines)
