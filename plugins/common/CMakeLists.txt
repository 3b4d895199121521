# Header-only helpers shared by several plugins (no registration, no state of its own).
add_library(manitrack_plugin_common INTERFACE)
target_include_directories(manitrack_plugin_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(manitrack_plugin_common INTERFACE manitrack::sdk)
