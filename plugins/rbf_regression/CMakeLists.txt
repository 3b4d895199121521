# rbf_regression: the class in a static library (linked by the plugin MODULE and by the
# tests), the registration macro alone in plugin.cpp.
add_library(rbf_regression_impl STATIC rbf_regression.cpp)
target_include_directories(rbf_regression_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(rbf_regression_impl
  PUBLIC manitrack::sdk
  PRIVATE NLopt::nlopt manitrack_plugin_common)
set_target_properties(rbf_regression_impl PROPERTIES POSITION_INDEPENDENT_CODE ON)

manitrack_add_plugin(rbf_regression SOURCES plugin.cpp LIBRARIES rbf_regression_impl)
