# manitrack::io: the file handling every app shares, once: reading whole input files (refusing
# directories, naming errno), atomic outputs (temporary file + rename, removed on SIGINT/SIGTERM)
# and checked writes to stdout. Static, position independent (linked by manitrack::data).
add_library(manitrack_io STATIC src/io.cpp)
add_library(manitrack::io ALIAS manitrack_io)
target_include_directories(manitrack_io PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(manitrack_io PUBLIC manitrack::sdk)
target_compile_features(manitrack_io PUBLIC cxx_std_17)
set_target_properties(manitrack_io PROPERTIES POSITION_INDEPENDENT_CODE ON)
