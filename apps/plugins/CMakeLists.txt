# manitrack-plugins: build/bin/manitrack-plugins
add_executable(manitrack-plugins main.cpp)
target_link_libraries(manitrack-plugins PRIVATE manitrack::app manitrack::registry manitrack::config)
install(TARGETS manitrack-plugins RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
