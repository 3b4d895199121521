# manitrack-train: build/bin/manitrack-train
if(NOT TARGET manitrack::tracking OR NOT TARGET manitrack::baselines)
  message(STATUS "apps/train: skipped until manitrack::tracking and manitrack::baselines exist")
  return()
endif()
add_executable(manitrack-train main.cpp)
target_link_libraries(manitrack-train PRIVATE manitrack::tracking manitrack::baselines manitrack::model
  manitrack::data Boost::program_options)
install(TARGETS manitrack-train RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
