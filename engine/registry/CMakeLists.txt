# manitrack::registry: discovers, checks and loads plugin libraries (Boost.DLL).
add_library(manitrack_registry STATIC
  src/registry.cpp
  src/report.cpp)
add_library(manitrack::registry ALIAS manitrack_registry)
target_include_directories(manitrack_registry PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Boost.DLL is header-only; BOOST_DLL_USE_STD_FS makes it use std::filesystem (the one
# filesystem library of the project) instead of Boost.Filesystem. dlerror() needs libdl.
target_link_libraries(manitrack_registry
  PUBLIC manitrack::sdk
  PRIVATE Boost::boost ${CMAKE_DL_LIBS})
target_compile_definitions(manitrack_registry PRIVATE BOOST_DLL_USE_STD_FS)
set_target_properties(manitrack_registry PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The installed plugin directory relative to the installed apps ("../lib/manitrack/plugins"):
# the registry resolves it from the running executable, so nothing absolute (neither this
# build tree nor the configure-time prefix) is compiled in (see "Discovery order" in registry.hpp).
file(RELATIVE_PATH _plugin_dir_from_bindir /${CMAKE_INSTALL_BINDIR} /${MANITRACK_PLUGIN_INSTALL_DIR})
target_compile_definitions(manitrack_registry PRIVATE
  MANITRACK_PLUGIN_DIR_FROM_BINDIR="${_plugin_dir_from_bindir}"
  MANITRACK_PLUGIN_INSTALL_SUBDIR="${MANITRACK_PLUGIN_INSTALL_DIR}")
