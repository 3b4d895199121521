if(NOT TARGET manitrack::tracking)
  message(STATUS "tests/model: skipped until manitrack::tracking exists")
  return()
endif()
manitrack_add_test(test_model
  SOURCES test_model.cpp
  LIBRARIES manitrack::tracking manitrack::model)
# The model tests train with the real plugins through the registry (build tree).
foreach(_plugin laplacian_eigenmaps nadaraya_watson gaussian_kde random_walk)
  if(TARGET ${_plugin})
    add_dependencies(test_model ${_plugin})
  endif()
endforeach()
