# random_walk: class in a static library (module, tests), registration only in the module.
add_library(random_walk_impl STATIC random_walk.cpp)
target_include_directories(random_walk_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(random_walk_impl PUBLIC manitrack::sdk)
set_target_properties(random_walk_impl PROPERTIES POSITION_INDEPENDENT_CODE ON)

manitrack_add_plugin(random_walk SOURCES plugin.cpp LIBRARIES random_walk_impl)
