# manitrack::schema: the engine's own config sections [model] [data] [train] [tracker], each
# declared once (an OptionTable per section, schema.hpp), with up-front validation of a config
# against them (validate_configs). Below engine/model and engine/tracking, which read the
# structs and declare no key.
add_library(manitrack_schema STATIC src/schema.cpp)
add_library(manitrack::schema ALIAS manitrack_schema)
target_include_directories(manitrack_schema PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(manitrack_schema
  PUBLIC manitrack::config manitrack::registry manitrack::data manitrack::estimator manitrack::sdk)
set_target_properties(manitrack_schema PROPERTIES POSITION_INDEPENDENT_CODE ON)
