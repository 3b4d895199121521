# manitrack_data: BVH, kinematics, pose encoding, metrics, virtual sensors, sensor CSV,
# datasets and benchmark splits. Static (position independent, so plugins may link it).
add_library(manitrack_data STATIC
  src/rotation.cpp
  src/bvh.cpp
  src/kinematics.cpp
  src/pose.cpp
  src/metrics.cpp
  src/sensors.cpp
  src/sensor_csv.cpp
  src/dataset.cpp
  src/ground_truth.cpp
  src/history.cpp
  src/self_calibration.cpp
  src/sensor_fit.cpp
  src/dropout.cpp
  src/pose_bvh.cpp
  src/synthesis.cpp)
add_library(manitrack::data ALIAS manitrack_data)
target_include_directories(manitrack_data PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
find_package(Threads REQUIRED)
target_link_libraries(manitrack_data PUBLIC manitrack::sdk manitrack::io Eigen3::Eigen PRIVATE Threads::Threads)
target_compile_features(manitrack_data PUBLIC cxx_std_17)
set_target_properties(manitrack_data PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Default data root: ../shared/data beside the source tree ($MANITRACK_DATA overrides).
get_filename_component(MANITRACK_DEFAULT_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
target_compile_definitions(manitrack_data PRIVATE MANITRACK_DEFAULT_DATA_DIR="${MANITRACK_DEFAULT_DATA_DIR}")
