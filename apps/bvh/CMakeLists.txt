# manitrack-bvh: build/bin/manitrack-bvh, an estimate or ground-truth CSV as BVH (docs/formats.md)
add_executable(manitrack-bvh main.cpp)
target_link_libraries(manitrack-bvh PRIVATE manitrack::app manitrack::report manitrack::model manitrack::data)
install(TARGETS manitrack-bvh RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
