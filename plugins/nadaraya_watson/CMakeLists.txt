# nadaraya_watson: the class in a static library (linked by the plugin MODULE and by the
# tests), the registration macro alone in plugin.cpp.
find_package(nanoflann REQUIRED)

add_library(nadaraya_watson_impl STATIC nadaraya_watson.cpp)
target_include_directories(nadaraya_watson_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(nadaraya_watson_impl
  PUBLIC manitrack::sdk
  PRIVATE NLopt::nlopt nanoflann::nanoflann manitrack_plugin_common)
set_target_properties(nadaraya_watson_impl PROPERTIES POSITION_INDEPENDENT_CODE ON)

manitrack_add_plugin(nadaraya_watson SOURCES plugin.cpp LIBRARIES nadaraya_watson_impl)
