cmake_minimum_required(VERSION 3.20)
project(manitrack VERSION 0.4.1 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MANITRACK_SANITIZE "Build with -fsanitize=address,undefined" OFF)
option(MANITRACK_BUILD_TESTS "Build the Catch2 tests" ON)
option(MANITRACK_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(MANITRACK_NATIVE "Optimise for this machine (-march=native)" OFF)
option(MANITRACK_FUZZ "Build the libFuzzer targets in fuzz/ (clang++ >= 14; ASan + UBSan; scripts/fuzz.sh)" OFF)

if(MANITRACK_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(MANITRACK_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "MANITRACK_FUZZ needs clang++ (libFuzzer), this build uses ${CMAKE_CXX_COMPILER_ID}: "
                        "configure a separate build dir with -DCMAKE_CXX_COMPILER=clang++ (scripts/fuzz.sh does)")
  endif()
  # Coverage instrumentation everywhere (plugins included: the model target loads them); the
  # libFuzzer main is linked into the fuzz targets only (fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -g)
  add_link_options(-fsanitize=address,undefined)
endif()
if(MANITRACK_NATIVE)
  add_compile_options(-march=native)
endif()
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

include(GNUInstallDirs)
# The build tree has the layout of an installation: apps in build/bin, libraries in
# build/lib, plugins in build/lib/manitrack/plugins. So every RUNPATH is the same relative
# one in the build tree and installed ($ORIGIN/../lib for apps, $ORIGIN/../.. for plugins),
# built in as is (BUILD_WITH_INSTALL_RPATH: CMake's install-time rewrite would pad the
# build RUNPATH with an empty entry, which the loader reads as the working directory), and
# the registry finds the plugins beside the running executable in both.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_BINDIR})
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR})
set(MANITRACK_PLUGIN_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/manitrack/plugins)
set(MANITRACK_PLUGIN_BUILD_DIR ${PROJECT_BINARY_DIR}/${MANITRACK_PLUGIN_INSTALL_DIR})
set(MANITRACK_LIBDIR ${CMAKE_INSTALL_LIBDIR})
# Build-tree RUNPATHs of targets that are not installed (tests, benchmarks) are relative to
# $ORIGIN too: the tree can move, and no absolute build path is written into a binary.
set(CMAKE_BUILD_RPATH_USE_ORIGIN ON)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)
set(CMAKE_CXX_VISIBILITY_PRESET hidden)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost 1.70 REQUIRED COMPONENTS program_options)
find_package(NLopt REQUIRED)

add_subdirectory(sdk)
include(sdk/cmake/ManitrackPlugin.cmake)
# <prefix>/share/manitrack: the shipped configs, the documentation and the SDK example (the
# last two also with --component sdk, for plugin authors).
set(MANITRACK_DATA_INSTALL_DIR ${CMAKE_INSTALL_DATADIR}/manitrack)
install(DIRECTORY share/configs/ DESTINATION ${MANITRACK_DATA_INSTALL_DIR}/configs)
install(DIRECTORY docs/ DESTINATION ${MANITRACK_DATA_INSTALL_DIR}/docs COMPONENT sdk)
install(FILES README.md DESTINATION ${MANITRACK_DATA_INSTALL_DIR}/docs COMPONENT sdk)
install(DIRECTORY sdk/examples/ DESTINATION ${MANITRACK_DATA_INSTALL_DIR}/examples COMPONENT sdk)
add_subdirectory(engine)
add_subdirectory(plugins)
add_subdirectory(apps)
if(MANITRACK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MANITRACK_FUZZ)
  add_subdirectory(fuzz)
endif()
if(MANITRACK_BUILD_BENCH)
  add_subdirectory(bench)
endif()
