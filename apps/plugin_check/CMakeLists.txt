# manitrack-plugin-check: build/bin/manitrack-plugin-check (installed with the apps). Loads a
# plugin library the way the engine does and runs the SDK's conformance checks on it
# (sdk/include/manitrack/sdk/testing/conformance.hpp; docs/plugins.md "Checking a plugin").
find_package(Threads REQUIRED)
add_executable(manitrack-plugin-check main.cpp)
target_link_libraries(manitrack-plugin-check PRIVATE manitrack::registry Boost::program_options Threads::Threads)
install(TARGETS manitrack-plugin-check RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
