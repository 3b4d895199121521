// libFuzzer target: INI parsing, composition and validation as manitrack-train does it
// (config sections, validate, resolved_ini), then the engine sections' typed values and the
// construction of every role's plugin with the given parameters (where the integer range
// checks live).
#include <cstddef>
#include <cstdint>
#include <string>

#include "manitrack/baselines/baselines.hpp"
#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/registry.hpp"
#include "manitrack/engine/train.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack;
using namespace manitrack::engine;

namespace {
const PluginRegistry& registry() {
  static const PluginRegistry r([] {
    PluginRegistry::Options o;
    o.use_environment = false;
    o.use_install_prefix = false;
    return o;
  }());
  return r;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool registered = [] {
    register_compound_methods();
    baselines::register_baseline_methods();
    return true;
  }();
  (void)registered;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const Config config = Config::from_string(text, "fuzz.ini");
    // Plugin directories named by the input are never searched: the fuzzer must not dlopen
    // what it writes (plugin_directories is still parsed).
    plugin_directories(config);
    const std::vector<SectionSpec> sections = config_sections(config, registry());
    validate(config, registry(), sections);
    resolved_ini(config, registry(), sections);
    fold_options(section_values(config, data_section()));
    TrainOptions::from(section_values(config, train_section()));
    TrackerOptions::from(section_values(config, tracker_section()));
    for (Role role : all_roles()) {
      if (!chooses(config, role, "")) continue;
      const ComponentChoice c = component(config, role, "");
      registry().create_plugin(c.plugin, kind_of(role), c.parameters, c.context);
    }
  } catch (const Error&) {
  }
  return 0;
}
