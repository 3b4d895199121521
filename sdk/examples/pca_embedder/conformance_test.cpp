// The SDK's conformance checks on this plugin, from the plugin's own test (docs/plugins.md
// "Checking a plugin"): the source of the plugin is compiled into this program, and the checks
// run on its descriptor directly, with no engine and no dynamic loading. The built library is
// checked the way the engine loads it by `manitrack-plugin-check libexample_pca.so` (the other
// test of CMakeLists.txt).
#include <iostream>

#include <manitrack/sdk/register.hpp>
#include <manitrack/sdk/testing/conformance.hpp>

// Exported by MANITRACK_REGISTER_PLUGIN in pca_embedder.cpp.
extern "C" const manitrack::PluginDescriptor* manitrack_plugin_descriptor();

int main() {
  manitrack::testing::ConformanceOptions options;  // N = 3000 poses of D = 62, as the engine trains
  const manitrack::testing::ConformanceReport report =
      manitrack::testing::check_plugin(*manitrack_plugin_descriptor(), options);
  std::cout << report.text();
  return report.passed() ? 0 : 1;
}
