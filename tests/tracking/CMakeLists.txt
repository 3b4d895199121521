manitrack_add_test(test_tracking
  SOURCES test_particle_filter.cpp
  LIBRARIES manitrack::tracking)
