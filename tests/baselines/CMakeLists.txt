manitrack_add_test(test_baselines
  SOURCES test_sensor_index.cpp test_nearest_neighbour.cpp test_direct_regression.cpp test_temporal_lookup.cpp
  LIBRARIES manitrack::baselines)
# direct_regression goes through the registry, which finds build/lib/manitrack/plugins/libnadaraya_watson.so.
add_dependencies(test_baselines nadaraya_watson)
