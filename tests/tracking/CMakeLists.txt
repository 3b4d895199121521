if(NOT TARGET manitrack::tracking)
  message(STATUS "tests/tracking: skipped until manitrack::tracking exists")
  return()
endif()
manitrack_add_test(test_tracking
  SOURCES test_particle_filter.cpp
  LIBRARIES manitrack::tracking)
if(TARGET manitrack-train AND TARGET manitrack-track)
  manitrack_add_test(test_apps
    SOURCES test_apps.cpp
    LIBRARIES manitrack::tracking manitrack::model manitrack::data)
  add_dependencies(test_apps manitrack-train manitrack-track manitrack-plugins)
  foreach(_plugin laplacian_eigenmaps nadaraya_watson gaussian_kde random_walk)
    if(TARGET ${_plugin})
      add_dependencies(test_apps ${_plugin})
    endif()
  endforeach()
  # The up-front validation case runs manitrack-evaluate too.
  if(TARGET manitrack-evaluate)
    add_dependencies(test_apps manitrack-evaluate)
  endif()
endif()
