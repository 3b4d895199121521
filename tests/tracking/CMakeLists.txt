manitrack_add_test(test_tracking
  SOURCES test_particle_filter.cpp test_filter_bank.cpp
  LIBRARIES manitrack::tracking)
# The apps end to end (train, track, evaluate's up-front validation), as subprocesses.
manitrack_add_test(test_apps
  SOURCES test_apps.cpp
  LIBRARIES manitrack::tracking manitrack::model manitrack::data)
add_dependencies(test_apps manitrack-train manitrack-track manitrack-plugins manitrack-evaluate
  laplacian_eigenmaps nadaraya_watson gaussian_kde random_walk)
