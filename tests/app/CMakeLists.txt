# engine/app: manitrack-track --stream's constant-memory latency histogram (latency.hpp).
manitrack_add_test(test_track_latency SOURCES test_latency_histogram.cpp LIBRARIES manitrack::app)
