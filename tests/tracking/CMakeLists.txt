manitrack_add_test(test_tracking
  SOURCES test_particle_filter.cpp test_filter_bank.cpp
  LIBRARIES manitrack::tracking)
