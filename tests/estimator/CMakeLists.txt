manitrack_add_test(test_estimator
  SOURCES test_activity_hmm.cpp
  LIBRARIES manitrack::estimator)
