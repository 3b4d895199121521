# manitrack::config: INI composition of plugins and engine sections (Boost.Program_options).
add_library(manitrack_config STATIC src/config.cpp)
add_library(manitrack::config ALIAS manitrack_config)
target_include_directories(manitrack_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(manitrack_config
  PUBLIC manitrack::registry manitrack::io
  PRIVATE Boost::program_options)
set_target_properties(manitrack_config PROPERTIES POSITION_INDEPENDENT_CODE ON)
