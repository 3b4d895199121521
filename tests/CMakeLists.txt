# Catch2 v2 (Debian's catch2 2.13): one shared main, one executable per test folder,
# each TEST_CASE registered with CTest through catch_discover_tests.
find_package(Catch2 2 REQUIRED)
include(Catch)

add_library(manitrack_catch_main STATIC catch_main.cpp)
target_link_libraries(manitrack_catch_main PUBLIC Catch2::Catch2)

# manitrack_add_test(<name> SOURCES ... [LIBRARIES ...])
function(manitrack_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBRARIES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE manitrack_catch_main ${ARG_LIBRARIES})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  target_compile_definitions(${name} PRIVATE
    MANITRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    MANITRACK_BINARY_DIR="${PROJECT_BINARY_DIR}")
  catch_discover_tests(${name} TEST_PREFIX "${name}: " PROPERTIES ENVIRONMENT
    "MANITRACK_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endfunction()

# tests/ mirrors the source tree: tests/<part> tests engine/<part>, tests/plugins/<plugin> tests
# plugins/<plugin>, tests/apps the apps (apps/), tests/sdk the SDK (sdk/); tests/install the
# installed package and tests/oracles the Python oracles (support, no source folder of their own).
# The engine's parts:
add_subdirectory(app)
add_subdirectory(baselines)
add_subdirectory(config)
add_subdirectory(data)
add_subdirectory(estimator)
add_subdirectory(evaluation)
add_subdirectory(io)
add_subdirectory(model)
add_subdirectory(registry)
add_subdirectory(report)
add_subdirectory(schema)
add_subdirectory(tracking)
# The plugins, the apps, the SDK, the package:
add_subdirectory(plugins)
add_subdirectory(apps)
add_subdirectory(sdk)
add_subdirectory(install)
