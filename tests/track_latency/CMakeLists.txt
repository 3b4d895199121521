# manitrack-track's constant-memory latency histogram (apps/track/latency.hpp).
manitrack_add_test(test_track_latency SOURCES test_latency_histogram.cpp)
target_include_directories(test_track_latency PRIVATE ${PROJECT_SOURCE_DIR}/apps/track)
