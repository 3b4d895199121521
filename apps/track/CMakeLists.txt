# manitrack-track: build/bin/manitrack-track
if(NOT TARGET manitrack::tracking OR NOT TARGET manitrack::baselines OR NOT TARGET manitrack::report)
  message(STATUS "apps/track: skipped until manitrack::tracking and manitrack::baselines exist")
  return()
endif()
add_executable(manitrack-track main.cpp)
target_link_libraries(manitrack-track PRIVATE manitrack::report manitrack::tracking manitrack::baselines manitrack::model
  manitrack::data Boost::program_options)
install(TARGETS manitrack-track RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
