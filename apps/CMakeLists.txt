# Installed apps find libmanitrack_sdk relative to themselves (bin/../lib), with no
# LD_LIBRARY_PATH; the same RUNPATH is built into build/bin (see the top-level CMakeLists).
file(RELATIVE_PATH _lib_from_bin /${CMAKE_INSTALL_BINDIR} /${CMAKE_INSTALL_LIBDIR})
set(CMAKE_INSTALL_RPATH "$ORIGIN/${_lib_from_bin}")
set(CMAKE_BUILD_WITH_INSTALL_RPATH ON)
# One app per folder.
add_subdirectory(bvh)
add_subdirectory(evaluate)
add_subdirectory(plugins)
add_subdirectory(plugin_check)
add_subdirectory(report)
add_subdirectory(synth)
add_subdirectory(track)
add_subdirectory(train)
