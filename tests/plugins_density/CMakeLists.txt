# Tests of the density plugins (gaussian_kde, random_walk). The scipy oracle runs through
# /usr/bin/python3 and the test fails when it is missing.
manitrack_add_test(test_plugins_density SOURCES test_gaussian_kde.cpp test_random_walk.cpp test_motion_field.cpp
  LIBRARIES gaussian_kde_impl random_walk_impl motion_field_impl)
# The nm -D check reads the registered modules.
add_dependencies(test_plugins_density gaussian_kde random_walk motion_field)
