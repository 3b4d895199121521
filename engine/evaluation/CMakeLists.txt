# manitrack_evaluation: scoring of per-frame estimates (Table 1, classification, confusion),
# idle-frame detection, fold aggregation and the Markdown / CSV / JSON report writers.
add_library(manitrack_evaluation STATIC
  src/idle.cpp
  src/report.cpp
  src/scoreboard.cpp)
add_library(manitrack::evaluation ALIAS manitrack_evaluation)
target_include_directories(manitrack_evaluation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(manitrack_evaluation PUBLIC manitrack::sdk Eigen3::Eigen
  PRIVATE Boost::filesystem)
set_target_properties(manitrack_evaluation PROPERTIES POSITION_INDEPENDENT_CODE ON)
