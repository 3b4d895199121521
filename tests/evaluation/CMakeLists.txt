manitrack_add_test(test_evaluation
  SOURCES test_scoreboard.cpp test_idle.cpp test_report.cpp
  LIBRARIES manitrack::scoring)
# The pipeline on real data (skips with a warning without ../shared/data).
manitrack_add_test(test_evaluation_run
  SOURCES test_run.cpp test_evaluate_app.cpp
  LIBRARIES manitrack::evaluation manitrack::baselines)
add_dependencies(test_evaluation_run manitrack-evaluate)
