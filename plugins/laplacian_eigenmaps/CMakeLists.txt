# laplacian_eigenmaps: the class in a static library (linked by the plugin module, the
# tests and the benchmark), the registration macro only in the module.
add_library(laplacian_eigenmaps_impl STATIC laplacian_eigenmaps.cpp)
target_include_directories(laplacian_eigenmaps_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(laplacian_eigenmaps_impl PUBLIC manitrack::sdk)
set_target_properties(laplacian_eigenmaps_impl PROPERTIES POSITION_INDEPENDENT_CODE ON)

manitrack_add_plugin(laplacian_eigenmaps SOURCES plugin.cpp LIBRARIES laplacian_eigenmaps_impl)
