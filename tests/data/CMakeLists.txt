manitrack_add_test(test_data
  SOURCES test_bvh.cpp test_pose.cpp test_sensors.cpp test_sensor_csv.cpp test_dataset.cpp
  LIBRARIES manitrack::data)
