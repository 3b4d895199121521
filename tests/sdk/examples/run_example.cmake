# cmake -P script run by CTest (see CMakeLists.txt for the variables it receives).
cmake_minimum_required(VERSION 3.20)

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " cmd "${ARGN}")
    message(FATAL_ERROR "sdk_example: command failed (${rc}): ${cmd}\n${out}\n${err}")
  endif()
  set(RUN_OUTPUT "${out}" PARENT_SCOPE)
endfunction()

set(prefix ${WORK_DIR}/prefix)
set(build ${WORK_DIR}/build)
file(REMOVE_RECURSE ${WORK_DIR})

# 1. Only the SDK component goes to the prefix.
run(${CMAKE_COMMAND} --install ${MANITRACK_BUILD_DIR} --prefix ${prefix} --component sdk)
foreach(f include/manitrack/sdk.hpp include/manitrack/sdk/register.hpp)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "sdk_example: the SDK install lacks ${f}")
  endif()
endforeach()
file(GLOB_RECURSE config_files ${prefix}/*/manitrack-sdk-config.cmake)
if(NOT config_files)
  message(FATAL_ERROR "sdk_example: no manitrack-sdk-config.cmake under ${prefix}")
endif()
if(EXISTS ${prefix}/bin/manitrack-plugins)
  message(FATAL_ERROR "sdk_example: the sdk component installed an application (component leak)")
endif()

# 2. Configure and build the example out of tree, seeing only the prefix.
set(launcher)
if(COMPILER_LAUNCHER)
  set(launcher -DCMAKE_CXX_COMPILER_LAUNCHER=${COMPILER_LAUNCHER})
endif()
run(${CMAKE_COMMAND} -S ${EXAMPLE_SOURCE_DIR} -B ${build} -G ${GENERATOR} -DCMAKE_BUILD_TYPE=Release
    -DCMAKE_CXX_COMPILER=${CXX_COMPILER} ${launcher} -DCMAKE_PREFIX_PATH=${prefix}
    -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF -DMANITRACK_PLUGIN_CHECK=${CHECKER})
file(STRINGS ${build}/CMakeCache.txt sdk_dir REGEX "^manitrack-sdk_DIR")
string(FIND "${sdk_dir}" "${prefix}" at)
if(at EQUAL -1)
  message(FATAL_ERROR "sdk_example: find_package(manitrack-sdk) did not use the installed prefix: ${sdk_dir}")
endif()
run(${CMAKE_COMMAND} --build ${build})
if(NOT EXISTS ${build}/libexample_pca.so)
  message(FATAL_ERROR "sdk_example: the build did not produce ${build}/libexample_pca.so")
endif()

# 3. Load it through the registry (Catch2 loader) and list it with manitrack-plugins.
set(ENV{MANITRACK_EXAMPLE_PLUGIN_DIR} ${build})
run(${LOADER})
message(STATUS "${RUN_OUTPUT}")
run(${LISTER} --plugin-path ${build} --name example_pca)
string(FIND "${RUN_OUTPUT}" "example_pca  [embedder]  version 1.0.0" listed)
if(listed EQUAL -1)
  message(FATAL_ERROR "sdk_example: manitrack-plugins did not describe example_pca:\n${RUN_OUTPUT}")
endif()

# 4. The example's own tests: the SDK's conformance checks, from its test program (header-only)
#    and by manitrack-plugin-check on the library (this build's checker; the SDK component has no apps).
run(${CMAKE_CTEST_COMMAND} --test-dir ${build} --output-on-failure)
message(STATUS "${RUN_OUTPUT}")
foreach(expected "example_pca_conformance [.]+ +Passed" "example_pca_plugin_check [.]+ +Passed"
                 "100% tests passed, 0 tests failed out of 2")
  if(NOT RUN_OUTPUT MATCHES "${expected}")
    message(FATAL_ERROR "sdk_example: the example's conformance tests did not pass (no '${expected}'):\n${RUN_OUTPUT}")
  endif()
endforeach()
message(STATUS "sdk_example: installed, built out of tree, loaded, listed and conformance-checked example_pca")
