# manitrack_add_plugin(<target> SOURCES <src>... [LIBRARIES <lib>...]
#                      [OUTPUT_DIRECTORY <dir>] [NO_INSTALL])
#
# Builds one plugin as a MODULE library named lib<target>.so with hidden visibility,
# linked to manitrack::sdk, with the RUNPATH "$ORIGIN:$ORIGIN/../.." (libraries beside it,
# and the lib/ folder two levels up, where libmanitrack_sdk is installed next to
# lib/manitrack/plugins). The RUNPATH is built in as is rather than rewritten at install
# time, because CMake's rewrite pads the build-tree RUNPATH with an empty entry, which the
# dynamic loader reads as the working directory. Inside this repository the output goes
# to build/lib/manitrack/plugins (the build tree mirrors an installation), where the
# registry looks; `cmake --install` puts it in <prefix>/lib/manitrack/plugins, where the
# installed apps look. OUTPUT_DIRECTORY overrides where the library is built; NO_INSTALL
# leaves it out of `cmake --install` (test fixtures use both).
function(manitrack_add_plugin target)
  cmake_parse_arguments(ARG "NO_INSTALL" "OUTPUT_DIRECTORY" "SOURCES;LIBRARIES" ${ARGN})
  add_library(${target} MODULE ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE manitrack::sdk ${ARG_LIBRARIES})
  set(_plugin_dir lib/manitrack/plugins)
  if(DEFINED MANITRACK_PLUGIN_INSTALL_DIR)
    set(_plugin_dir ${MANITRACK_PLUGIN_INSTALL_DIR})
  endif()
  set(_libdir lib)
  if(DEFINED MANITRACK_LIBDIR)
    set(_libdir ${MANITRACK_LIBDIR})
  endif()
  file(RELATIVE_PATH _lib_from_plugins /${_plugin_dir} /${_libdir})
  set_target_properties(${target} PROPERTIES
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    INSTALL_RPATH "$ORIGIN;$ORIGIN/${_lib_from_plugins}")
  if(ARG_NO_INSTALL)
    # Never installed, so never rewritten (no padding): "$ORIGIN" and the directories of
    # the libraries it links, made relative to $ORIGIN by BUILD_RPATH_USE_ORIGIN.
    set_target_properties(${target} PROPERTIES BUILD_RPATH "$ORIGIN" BUILD_RPATH_USE_ORIGIN ON)
  else()
    set_target_properties(${target} PROPERTIES BUILD_WITH_INSTALL_RPATH ON)
  endif()
  if(ARG_OUTPUT_DIRECTORY)
    set_target_properties(${target} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${ARG_OUTPUT_DIRECTORY})
  elseif(DEFINED MANITRACK_PLUGIN_BUILD_DIR)
    set_target_properties(${target} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${MANITRACK_PLUGIN_BUILD_DIR})
  endif()
  if(NOT ARG_NO_INSTALL)
    install(TARGETS ${target} LIBRARY DESTINATION ${_plugin_dir})
  endif()
endfunction()
