# manitrack_baselines: the frame-by-frame baselines (nearest_neighbour, direct_regression)
# as engine::Estimators in the method table; see include/manitrack/baselines/baselines.hpp.
find_package(nanoflann REQUIRED)
add_library(manitrack_baselines STATIC
  src/baselines.cpp
  src/sensor_index.cpp
  src/temporal_lookup.cpp)
add_library(manitrack::baselines ALIAS manitrack_baselines)
target_include_directories(manitrack_baselines PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(manitrack_baselines
  PUBLIC manitrack::estimator manitrack::registry manitrack::config manitrack::data
  PRIVATE nanoflann::nanoflann)
set_target_properties(manitrack_baselines PROPERTIES POSITION_INDEPENDENT_CODE ON)
