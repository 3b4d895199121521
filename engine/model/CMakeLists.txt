# manitrack_model: the compound motion model (training, save/load) and the model file.
add_library(manitrack_model STATIC
  src/compound_model.cpp
  src/model_file.cpp
  src/sensor_fit_estimator.cpp
  src/session.cpp
  src/train.cpp)
add_library(manitrack::model ALIAS manitrack_model)
target_include_directories(manitrack_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(manitrack_model PUBLIC manitrack::schema manitrack::estimator manitrack::data manitrack::config
  manitrack::registry manitrack::sdk Eigen3::Eigen)
set_target_properties(manitrack_model PROPERTIES POSITION_INDEPENDENT_CODE ON)
