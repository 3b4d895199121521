# manitrack::app: what the command-line apps share, once: the frame of a main (options, --help,
# exit status, temporaries removed on SIGINT/SIGTERM; command_line.hpp), the start-up sequence
# (methods, config or model file, plugin registry, up-front validation; startup.hpp) and the
# tracking run of manitrack-track (recorded or streamed; track_run.hpp).
add_library(manitrack_app STATIC
  src/command_line.cpp
  src/startup.cpp
  src/track_run.cpp)
add_library(manitrack::app ALIAS manitrack_app)
target_include_directories(manitrack_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(manitrack_app
  PUBLIC manitrack::tracking manitrack::model manitrack::config manitrack::registry manitrack::io Boost::program_options
  PRIVATE manitrack::baselines manitrack::report manitrack::data)
