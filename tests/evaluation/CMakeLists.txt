manitrack_add_test(test_evaluation
  SOURCES test_scoreboard.cpp test_idle.cpp test_report.cpp
  LIBRARIES manitrack::scoring Boost::filesystem)
