# libmanitrack_sdk: the small shared library every plugin links. It holds the key
# functions (virtual destructors) of the plugin interfaces and manitrack::Error, so
# their typeinfo is unique across the engine and all plugins.
add_library(manitrack_sdk SHARED
  src/archive.cpp
  src/capabilities.cpp
  src/error.cpp
  src/parameters.cpp
  src/plugin.cpp)
add_library(manitrack::sdk ALIAS manitrack_sdk)
target_compile_definitions(manitrack_sdk PRIVATE MANITRACK_SDK_BUILDING)
target_include_directories(manitrack_sdk PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(manitrack_sdk PUBLIC Eigen3::Eigen)
target_compile_features(manitrack_sdk PUBLIC cxx_std_17)
# Eigen matrices cross the plugin boundary (returned by plugins, freed by the engine, and
# the reverse), so a plugin must allocate the way the engine frees. Eigen's allocator
# depends on compile flags: under AddressSanitizer it stops relying on malloc alignment,
# and -march=native with AVX raises the alignment to 32 bytes; a plugin built without the
# flag then hands over blocks the engine frees at the wrong address (heap corruption, or
# an ASan report). The installed SDK target therefore carries these flags to every
# out-of-tree plugin (in-tree targets get them from the top-level CMakeLists).
if(MANITRACK_SANITIZE)
  target_compile_options(manitrack_sdk INTERFACE $<INSTALL_INTERFACE:-fsanitize=address,undefined -fno-omit-frame-pointer>)
  target_link_options(manitrack_sdk INTERFACE $<INSTALL_INTERFACE:-fsanitize=address,undefined>)
endif()
if(MANITRACK_NATIVE)
  target_compile_options(manitrack_sdk INTERFACE $<INSTALL_INTERFACE:-march=native>)
endif()
set_target_properties(manitrack_sdk PROPERTIES
  EXPORT_NAME sdk
  VERSION ${PROJECT_VERSION}
  SOVERSION 0)

include(CMakePackageConfigHelpers)
set(MANITRACK_SDK_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/manitrack-sdk)
# Everything a plugin author needs is in the install component "sdk":
#   cmake --install <build> --prefix <dir> --component sdk
install(TARGETS manitrack_sdk EXPORT manitrack-sdk-targets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT sdk
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT sdk
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT sdk)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT sdk)
install(EXPORT manitrack-sdk-targets NAMESPACE manitrack:: DESTINATION ${MANITRACK_SDK_CMAKE_DIR} COMPONENT sdk)
configure_package_config_file(cmake/manitrack-sdk-config.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/manitrack-sdk-config.cmake
  INSTALL_DESTINATION ${MANITRACK_SDK_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/manitrack-sdk-config-version.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES
  ${CMAKE_CURRENT_BINARY_DIR}/manitrack-sdk-config.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/manitrack-sdk-config-version.cmake
  cmake/ManitrackPlugin.cmake
  DESTINATION ${MANITRACK_SDK_CMAKE_DIR} COMPONENT sdk)
