# engine/io: atomic outputs (the readers' refusals are tested with each reader, tests/data).
manitrack_add_test(test_io SOURCES test_io.cpp LIBRARIES manitrack::io)
