# manitrack-synth: build/bin/manitrack-synth (docs/formats.md, docs/data.md)
add_executable(manitrack-synth main.cpp)
target_link_libraries(manitrack-synth PRIVATE manitrack::data Boost::program_options Boost::filesystem)
install(TARGETS manitrack-synth RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
