# manitrack_report: what a person opens. Motion out as BVH for the apps (the writer itself is
# engine/data's pose_bvh) and the self-contained HTML report (assets/ are inlined into every
# report through the generated report_assets.cpp; nothing is fetched at view time).
set(_assets ${CMAKE_CURRENT_SOURCE_DIR}/assets)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_assets}/report.js ${_assets}/report.css)
file(READ ${_assets}/report.js MANITRACK_REPORT_JS)
file(READ ${_assets}/report.css MANITRACK_REPORT_CSS)
configure_file(src/report_assets.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/report_assets.cpp @ONLY)
add_library(manitrack_report STATIC
  src/csv_table.cpp
  src/motion_export.cpp
  src/html_report.cpp
  src/particle_mass.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/report_assets.cpp)
add_library(manitrack::report ALIAS manitrack_report)
target_include_directories(manitrack_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(manitrack_report PUBLIC manitrack::tracking manitrack::model manitrack::data manitrack::config manitrack::sdk Eigen3::Eigen)
set_target_properties(manitrack_report PROPERTIES POSITION_INDEPENDENT_CODE ON)
