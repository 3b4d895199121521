# manitrack_estimator: the Estimator interface (one trained method) and the method table
# shared by the compound model, the baselines, the model file and the evaluator.
add_library(manitrack_estimator STATIC src/estimator.cpp src/activity_hmm.cpp)
add_library(manitrack::estimator ALIAS manitrack_estimator)
target_include_directories(manitrack_estimator PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/include
  # data/contract.hpp is header-only and shared; the full data library is linked by users.
  ${PROJECT_SOURCE_DIR}/engine/data/include)
target_link_libraries(manitrack_estimator PUBLIC manitrack::sdk Eigen3::Eigen)
set_target_properties(manitrack_estimator PROPERTIES POSITION_INDEPENDENT_CODE ON)
