# motion_field: learned latent dynamics. The class in a static library (module, tests), the
# registration only in the module.
find_package(nanoflann REQUIRED)
add_library(motion_field_impl STATIC motion_field.cpp)
target_include_directories(motion_field_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(motion_field_impl PUBLIC manitrack::sdk PRIVATE nanoflann::nanoflann)
set_target_properties(motion_field_impl PROPERTIES POSITION_INDEPENDENT_CODE ON)

manitrack_add_plugin(motion_field SOURCES plugin.cpp LIBRARIES motion_field_impl)
