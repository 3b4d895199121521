# manitrack-synth: build/bin/manitrack-synth (docs/formats.md, docs/data.md)
add_executable(manitrack-synth main.cpp)
target_link_libraries(manitrack-synth PRIVATE manitrack::app manitrack::data)
install(TARGETS manitrack-synth RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
