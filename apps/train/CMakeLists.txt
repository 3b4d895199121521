# manitrack-train: build/bin/manitrack-train
add_executable(manitrack-train main.cpp)
target_link_libraries(manitrack-train PRIVATE manitrack::app manitrack::model manitrack::data)
install(TARGETS manitrack-train RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
