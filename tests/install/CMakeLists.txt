# The package as users get it (issue 14) and the RUNPATH rule (issue 13, defect 12).
find_program(MANITRACK_READELF readelf)
if(NOT MANITRACK_READELF)
  message(STATUS "tests/install: skipped, readelf not found (binutils)")
  return()
endif()
# Every binary and plugin of the build tree: no empty or relative RUNPATH entry.
add_test(NAME runpath_build_tree
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_runpath.sh ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_BINDIR}
    ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR} ${PROJECT_BINARY_DIR}/tests ${PROJECT_BINARY_DIR}/bench)
# Install, hide the build tree, run the installed apps, build + install the SDK example.
# RUN_SERIAL: the build tree is renamed while it runs, so no other test may run meanwhile.
add_test(NAME install_package
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_package.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(install_package PROPERTIES RUN_SERIAL TRUE TIMEOUT 600)
