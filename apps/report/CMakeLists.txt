# manitrack-report: build/bin/manitrack-report (docs/report.md)
add_executable(manitrack-report main.cpp)
target_link_libraries(manitrack-report PRIVATE manitrack::app manitrack::report manitrack::model)
install(TARGETS manitrack-report RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
