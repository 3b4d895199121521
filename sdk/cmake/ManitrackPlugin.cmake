# manitrack_add_plugin(<target> SOURCES <src>... [LIBRARIES <lib>...]
#                      [OUTPUT_DIRECTORY <dir>] [NO_INSTALL])
#
# Builds one plugin as a MODULE library named lib<target>.so with hidden visibility,
# an $ORIGIN RUNPATH (so libraries installed beside it are found), linked to
# manitrack::sdk. Inside this repository the output goes to build/plugins, where the
# registry looks first; `cmake --install` puts it in <prefix>/lib/manitrack/plugins.
# OUTPUT_DIRECTORY overrides where the library is built; NO_INSTALL leaves it out of
# `cmake --install` (test fixtures use both).
function(manitrack_add_plugin target)
  cmake_parse_arguments(ARG "NO_INSTALL" "OUTPUT_DIRECTORY" "SOURCES;LIBRARIES" ${ARGN})
  add_library(${target} MODULE ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE manitrack::sdk ${ARG_LIBRARIES})
  set_target_properties(${target} PROPERTIES
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    BUILD_RPATH "$ORIGIN;$ORIGIN/../lib"
    INSTALL_RPATH "$ORIGIN;$ORIGIN/..")
  if(ARG_OUTPUT_DIRECTORY)
    set_target_properties(${target} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${ARG_OUTPUT_DIRECTORY})
  elseif(DEFINED MANITRACK_PLUGIN_BUILD_DIR)
    set_target_properties(${target} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${MANITRACK_PLUGIN_BUILD_DIR})
  endif()
  if(DEFINED MANITRACK_PLUGIN_INSTALL_DIR AND NOT ARG_NO_INSTALL)
    install(TARGETS ${target} LIBRARY DESTINATION ${MANITRACK_PLUGIN_INSTALL_DIR})
  endif()
endfunction()
