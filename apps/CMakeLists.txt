# Installed apps find libmanitrack_sdk relative to themselves (bin/../lib), with no
# LD_LIBRARY_PATH; the same RUNPATH is built into build/bin (see the top-level CMakeLists).
file(RELATIVE_PATH _lib_from_bin /${CMAKE_INSTALL_BINDIR} /${CMAKE_INSTALL_LIBDIR})
set(CMAKE_INSTALL_RPATH "$ORIGIN/${_lib_from_bin}")
set(CMAKE_BUILD_WITH_INSTALL_RPATH ON)
# Every sub-folder with a CMakeLists.txt is one component (one plugin, one app, ...).
file(GLOB _children LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT _children)
foreach(_child IN LISTS _children)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${_child}/CMakeLists.txt)
    add_subdirectory(${_child})
  endif()
endforeach()
