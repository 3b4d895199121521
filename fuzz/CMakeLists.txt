# libFuzzer targets (MANITRACK_FUZZ=ON; clang++ 14 or later; scripts/fuzz.sh builds and runs them).
# The whole tree is compiled with -fsanitize=fuzzer-no-link,address,undefined (top-level
# CMakeLists.txt), each target here links libFuzzer's main with -fsanitize=fuzzer.
set(_targets bvh sensor_csv manifest config model)
foreach(_t IN LISTS _targets)
  add_executable(fuzz_${_t} fuzz_${_t}.cpp)
  target_link_options(fuzz_${_t} PRIVATE -fsanitize=fuzzer)
  set_target_properties(fuzz_${_t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  target_compile_definitions(fuzz_${_t} PRIVATE MANITRACK_BINARY_DIR="${PROJECT_BINARY_DIR}")
endforeach()
target_link_libraries(fuzz_bvh PRIVATE manitrack::data)
target_link_libraries(fuzz_sensor_csv PRIVATE manitrack::data)
target_link_libraries(fuzz_manifest PRIVATE manitrack::data)
target_link_libraries(fuzz_config PRIVATE manitrack::tracking manitrack::baselines manitrack::config)
target_link_libraries(fuzz_model PRIVATE manitrack::tracking manitrack::baselines manitrack::model)
target_include_directories(fuzz_model PRIVATE ${PROJECT_SOURCE_DIR}/tests/model)
# The config and model targets create plugins through the registry (build tree).
foreach(_plugin laplacian_eigenmaps nadaraya_watson gaussian_kde random_walk pca rbf_regression)
  if(TARGET ${_plugin})
    add_dependencies(fuzz_config ${_plugin})
    add_dependencies(fuzz_model ${_plugin})
  endif()
endforeach()
# Writes the model seed (a small synthetic two-activity model) for the model target's corpus.
add_executable(fuzz_model_seed model_seed.cpp)
target_link_libraries(fuzz_model_seed PRIVATE manitrack::tracking manitrack::model manitrack::baselines)
target_include_directories(fuzz_model_seed PRIVATE ${PROJECT_SOURCE_DIR}/tests/model)
set_target_properties(fuzz_model_seed PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
