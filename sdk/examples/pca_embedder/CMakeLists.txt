# A third-party manitrack plugin, built outside the manitrack tree against an installed SDK:
#
#   cmake --install <manitrack-build> --prefix $HOME/manitrack-sdk --component sdk
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=$HOME/manitrack-sdk
#   cmake --build build
#   manitrack-plugins --plugin-path build --name example_pca
#   ctest --test-dir build          # the SDK's conformance checks (docs/plugins.md "Checking a plugin")
cmake_minimum_required(VERSION 3.20)
project(example_pca_embedder LANGUAGES CXX)

find_package(manitrack-sdk REQUIRED)
manitrack_add_plugin(example_pca SOURCES pca_embedder.cpp)

# Its tests: the SDK's conformance checks (docs/plugins.md "Checking a plugin").
enable_testing()
find_package(Threads REQUIRED)
# 1. From the plugin's own test program, on its descriptor (header-only, the SDK is enough).
add_executable(example_pca_conformance conformance_test.cpp pca_embedder.cpp)
target_link_libraries(example_pca_conformance PRIVATE manitrack::sdk Threads::Threads)
add_test(NAME example_pca_conformance COMMAND example_pca_conformance)
# 2. On the built library, loaded as the engine loads it, by the installed manitrack-plugin-check
#    (in <prefix>/bin of a full installation; found through CMAKE_PREFIX_PATH).
find_program(MANITRACK_PLUGIN_CHECK manitrack-plugin-check)
if(MANITRACK_PLUGIN_CHECK)
  add_test(NAME example_pca_plugin_check COMMAND ${MANITRACK_PLUGIN_CHECK} $<TARGET_FILE:example_pca>)
else()
  message(STATUS "example_pca: manitrack-plugin-check not found (it comes with the apps, not the SDK component); "
                 "only the header-based conformance test is defined")
endif()
