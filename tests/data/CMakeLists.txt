manitrack_add_test(test_data
  SOURCES test_bvh.cpp test_pose.cpp test_pose_bvh.cpp test_sensors.cpp test_sensor_csv.cpp test_dataset.cpp test_synth.cpp
    test_history.cpp test_hardening.cpp test_dropout.cpp test_self_calibration.cpp test_sensor_fit.cpp
  LIBRARIES manitrack::data)
# test_synth runs the app.
add_dependencies(test_data manitrack-synth)
