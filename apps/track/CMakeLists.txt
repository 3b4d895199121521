# manitrack-track: build/bin/manitrack-track
add_executable(manitrack-track main.cpp)
target_link_libraries(manitrack-track PRIVATE manitrack::app)
install(TARGETS manitrack-track RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
