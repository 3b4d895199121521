# manitrack-evaluate: build/bin/manitrack-evaluate (docs/evaluation.md)
if(NOT TARGET manitrack::evaluation OR NOT TARGET manitrack::tracking)
  message(STATUS "apps/evaluate: skipped until manitrack::evaluation and manitrack::tracking exist")
  return()
endif()
add_executable(manitrack-evaluate main.cpp)
target_link_libraries(manitrack-evaluate PRIVATE manitrack::evaluation manitrack::baselines manitrack::tracking
  Boost::program_options Boost::filesystem)
install(TARGETS manitrack-evaluate RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
