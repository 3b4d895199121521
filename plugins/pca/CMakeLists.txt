# pca: class in a static library (module, tests), registration only in the module.
add_library(pca_impl STATIC pca.cpp)
target_include_directories(pca_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(pca_impl PUBLIC manitrack::sdk)
set_target_properties(pca_impl PROPERTIES POSITION_INDEPENDENT_CODE ON)

manitrack_add_plugin(pca SOURCES plugin.cpp LIBRARIES pca_impl)
