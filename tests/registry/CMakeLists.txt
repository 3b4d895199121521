# Registry tests. Fixture plugins are built only for the tests, into three directories
# under <build>/tests/fixtures (never into build/lib/manitrack/plugins, never installed):
#   good/    one good plugin of each kind + one whose factory throws
#   broken/  wrong ABI, missing descriptor, not a plugin, unresolved symbol, bad
#            parameter default, an empty declared range, a file that is not ELF at all
#   shadow/  a second fixture_embedder (version 2.0.0) for search-order tests
set(MANITRACK_FIXTURE_DIR ${PROJECT_BINARY_DIR}/tests/fixtures)
set(_fixtures)
function(_fixture target dir source)
  manitrack_add_plugin(${target} SOURCES fixtures/${source}
    OUTPUT_DIRECTORY ${MANITRACK_FIXTURE_DIR}/${dir} NO_INSTALL)
  set(_fixtures ${_fixtures} ${target} PARENT_SCOPE)
endfunction()

_fixture(fixture_embedder good fixture_embedder.cpp)
_fixture(fixture_regressor good fixture_regressor.cpp)
_fixture(fixture_prior good fixture_prior.cpp)
_fixture(fixture_dynamics good fixture_dynamics.cpp)
_fixture(fixture_throwing good fixture_throwing.cpp)
_fixture(fixture_bad_abi broken fixture_bad_abi.cpp)
_fixture(fixture_no_descriptor broken fixture_no_descriptor.cpp)
_fixture(fixture_not_plugin broken fixture_not_plugin.cpp)
_fixture(fixture_unresolved broken fixture_unresolved.cpp)
_fixture(fixture_bad_default broken fixture_bad_default.cpp)
_fixture(fixture_bad_range broken fixture_bad_range.cpp)
_fixture(fixture_embedder_v2 shadow fixture_embedder.cpp)
target_compile_definitions(fixture_embedder_v2 PRIVATE FIXTURE_VERSION="2.0.0")
# The unresolved-symbol fixture must link even though a symbol is missing; that is the point.
target_link_options(fixture_unresolved PRIVATE -Wl,--allow-shlib-undefined -Wl,-z,undefs)
# A "library" that is not an ELF file: dlopen must fail and say why.
file(WRITE ${MANITRACK_FIXTURE_DIR}/broken/libgarbage.so "this is not a shared library\n")

add_custom_target(manitrack_test_fixtures DEPENDS ${_fixtures})

manitrack_add_test(test_registry SOURCES test_registry.cpp LIBRARIES manitrack::registry ${CMAKE_DL_LIBS})
add_dependencies(test_registry manitrack_test_fixtures)
target_compile_definitions(test_registry PRIVATE MANITRACK_FIXTURE_DIR="${MANITRACK_FIXTURE_DIR}")

# manitrack-plugins end to end: lists fixtures (good and broken, with reasons) and fails
# with the registry's message for a missing name.
add_test(NAME manitrack_plugins_lists_fixtures
  COMMAND manitrack-plugins --plugin-path ${MANITRACK_FIXTURE_DIR}/good --plugin-path ${MANITRACK_FIXTURE_DIR}/broken)
set_tests_properties(manitrack_plugins_lists_fixtures PROPERTIES
  ENVIRONMENT "MANITRACK_PLUGIN_PATH="
  PASS_REGULAR_EXPRESSION "fixture_regressor  \\[regressor\\]  version 1\\.0\\.0.*Broken libraries \\(7\\).*SDK ABI version 999.*Directories searched, in order:\n  1\\. [^\n]*/good  \\(option\\)  5 lib\\*\\.so files")
add_test(NAME manitrack_plugins_missing_name
  COMMAND manitrack-plugins --plugin-path ${MANITRACK_FIXTURE_DIR}/good --name fixture_priro)
set_tests_properties(manitrack_plugins_missing_name PROPERTIES
  PASS_REGULAR_EXPRESSION "no plugin named 'fixture_priro'; did you mean 'fixture_prior'")
add_test(NAME manitrack_plugins_missing_name_fails COMMAND manitrack-plugins --plugin-path ${MANITRACK_FIXTURE_DIR}/good --name fixture_priro)
set_tests_properties(manitrack_plugins_missing_name_fails PROPERTIES WILL_FAIL TRUE)
# --config: the directories of a config's [plugins] path (relative to the config file).
file(WRITE ${MANITRACK_FIXTURE_DIR}/fixtures.ini "[plugins]\npath = good\n")
add_test(NAME manitrack_plugins_config_path
  COMMAND manitrack-plugins --config ${MANITRACK_FIXTURE_DIR}/fixtures.ini --name fixture_dynamics)
set_tests_properties(manitrack_plugins_config_path PROPERTIES
  PASS_REGULAR_EXPRESSION "fixture_dynamics  \\[dynamics\\]  version 1\\.0\\.0\n    test fixture: constant drift\n    file: [^\n]*/fixtures/good/libfixture_dynamics\\.so")
