if(NOT TARGET manitrack::tracking)
  message(STATUS "tests/tracking: skipped until manitrack::tracking exists")
  return()
endif()
manitrack_add_test(test_tracking
  SOURCES test_particle_filter.cpp
  LIBRARIES manitrack::tracking)
