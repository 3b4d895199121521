# gaussian_kde: class in a static library (module, tests, bench), registration only in the module.
find_package(nanoflann REQUIRED)
add_library(gaussian_kde_impl STATIC gaussian_kde.cpp)
target_include_directories(gaussian_kde_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(gaussian_kde_impl PUBLIC manitrack::sdk PRIVATE NLopt::nlopt nanoflann::nanoflann)
set_target_properties(gaussian_kde_impl PROPERTIES POSITION_INDEPENDENT_CODE ON)

manitrack_add_plugin(gaussian_kde SOURCES plugin.cpp LIBRARIES gaussian_kde_impl)
