# Google Benchmark suites; one folder per suite.
find_package(benchmark REQUIRED)
# Every sub-folder with a CMakeLists.txt is one component (one plugin, one app, ...).
file(GLOB _children LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT _children)
foreach(_child IN LISTS _children)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${_child}/CMakeLists.txt)
    add_subdirectory(${_child})
  endif()
endforeach()
