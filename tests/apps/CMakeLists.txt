# The apps (apps/) end to end, as subprocesses: train, track and evaluate's up-front validation.
# (manitrack-evaluate's own runs are tests/evaluation's, manitrack-synth's tests/data's,
# manitrack-report's and manitrack-bvh's tests/report's, manitrack-plugins' tests/registry's.)
manitrack_add_test(test_apps
  SOURCES test_apps.cpp
  LIBRARIES manitrack::tracking manitrack::model manitrack::data)
add_dependencies(test_apps manitrack-train manitrack-track manitrack-plugins manitrack-evaluate
  laplacian_eigenmaps nadaraya_watson gaussian_kde random_walk)
# manitrack-plugin-check (apps/plugin_check).
add_subdirectory(plugin_check)
