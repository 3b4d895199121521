# manitrack-evaluate: build/bin/manitrack-evaluate (docs/evaluation.md)
add_executable(manitrack-evaluate main.cpp)
target_link_libraries(manitrack-evaluate PRIVATE manitrack::app manitrack::evaluation)
install(TARGETS manitrack-evaluate RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
