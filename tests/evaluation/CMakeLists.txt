manitrack_add_test(test_evaluation
  SOURCES test_scoreboard.cpp test_idle.cpp test_report.cpp
  LIBRARIES manitrack::scoring Boost::filesystem)
# The pipeline on real data (skips with a warning without ../shared/data).
if(TARGET manitrack::evaluation)
  manitrack_add_test(test_evaluation_run
    SOURCES test_run.cpp test_evaluate_app.cpp
    LIBRARIES manitrack::evaluation manitrack::baselines Boost::filesystem)
  if(TARGET manitrack-evaluate)
    add_dependencies(test_evaluation_run manitrack-evaluate)
  endif()
endif()
