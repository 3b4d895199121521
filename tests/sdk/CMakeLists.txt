# The SDK (sdk/) as a plugin author gets it: its example plugin built out of tree (examples/).
add_subdirectory(examples)
