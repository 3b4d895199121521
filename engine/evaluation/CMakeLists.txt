# manitrack_scoring: scoring of per-frame estimates (Table 1, classification, confusion),
# idle-frame detection, fold aggregation and the Markdown / CSV / JSON report writers.
# Depends on the SDK only, so it is unit-tested on hand-made estimates.
add_library(manitrack_scoring STATIC
  src/idle.cpp
  src/report.cpp
  src/scoreboard.cpp)
add_library(manitrack::scoring ALIAS manitrack_scoring)
target_include_directories(manitrack_scoring PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(manitrack_scoring PUBLIC manitrack::sdk Eigen3::Eigen PRIVATE manitrack::io)
set_target_properties(manitrack_scoring PROPERTIES POSITION_INDEPENDENT_CODE ON)

# manitrack_evaluation: running Estimators over folds (run.hpp, with the data side's
# metrics) and the whole protocol behind manitrack-evaluate (evaluate.hpp).
# The data library is declared in engine/data (added before this folder; engine/model,
# which needs it too, comes after: target names resolve at generate time).
add_library(manitrack_evaluation STATIC
  src/evaluate.cpp
  src/idle_report.cpp
  src/method_list.cpp
  src/run.cpp)
add_library(manitrack::evaluation ALIAS manitrack_evaluation)
target_link_libraries(manitrack_evaluation
  PUBLIC manitrack::scoring manitrack::estimator manitrack::data manitrack::model manitrack::config
         manitrack::registry)
set_target_properties(manitrack_evaluation PROPERTIES POSITION_INDEPENDENT_CODE ON)
