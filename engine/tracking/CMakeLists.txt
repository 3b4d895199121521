# manitrack_tracking: the switching particle filter and the compound / global-manifold
# estimators (registered in the method table by register_compound_methods()).
find_package(nanoflann REQUIRED)
add_library(manitrack_tracking STATIC
  src/particle_filter.cpp
  src/filter_bank.cpp
  src/compound_estimator.cpp
  src/estimate_csv.cpp)
add_library(manitrack::tracking ALIAS manitrack_tracking)
target_include_directories(manitrack_tracking PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(manitrack_tracking PUBLIC manitrack::model manitrack::schema manitrack::estimator manitrack::sdk Eigen3::Eigen
  PRIVATE nanoflann::nanoflann)
set_target_properties(manitrack_tracking PROPERTIES POSITION_INDEPENDENT_CODE ON)
