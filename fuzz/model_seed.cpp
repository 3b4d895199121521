// Writes the model target's seed: the two-activity synthetic model of tests/model (a few tens
// of kB), with the compound method, the global manifold, and the self-calibrating temporal lookup
// (a baseline whose state holds its options). Usage: fuzz_model_seed DIR
#include <cstdio>
#include <string>

#include "manitrack/baselines/baselines.hpp"
#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/engine/session.hpp"
#include "manitrack/sdk/error.hpp"
#include "synthetic_set.hpp"

using namespace manitrack;
using namespace manitrack::engine;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_model_seed DIR\n");
    return 2;
  }
  try {
    register_compound_methods();
    baselines::register_baseline_methods();
    PluginRegistry::Options o;
    o.use_environment = false;
    o.use_install_prefix = false;
    const PluginRegistry registry(o);
    // Exact kernel sums instead of tabulated grids: the grids are rebuilt on every load, which
    // under ASan takes most of a second and would leave the fuzzer a few inputs per second.
    std::string text = synthetic_set::config_text();
    for (const char* role : {"[pose_regressor]\nplugin = nadaraya_watson\n", "[sensor_regressor]\nplugin = nadaraya_watson\n",
                             "[prior]\nplugin = gaussian_kde\n"}) {
      const std::size_t at = text.find(role);
      if (at == std::string::npos) throw Error(std::string("synthetic config has no ") + role);
      text.insert(at + std::string(role).size(), "evaluation = exact\n");
    }
    const Config config = Config::from_string(text, "synthetic.ini");
    const TrainContext ctx{config, registry, nullptr, false};
    const TrainingSet set = synthetic_set::training_set();
    SensorSetup sensors;
    sensors.sensors = {{"a", "SegA", "EndA", "left"}, {"b", "SegB", "EndB", "right"}};
    sensors.columns = set.sensor_columns;
    for (const char* method : {"compound", "global_manifold"}) {
      TrainedMethod t = train_method(method, set, sensors, ctx, text);
      write_model_file(std::string(argv[1]) + "/" + method + ".mtm", t.file);
    }
    const std::string lookup_text =
        text + "\n[temporal_lookup]\noffsets = 0,-2\nactivity = hmm\nhmm_neighbours = 5\nself_calibration = neighbours\n";
    const Config lookup_config = Config::from_string(lookup_text, "synthetic.ini");
    const TrainContext lookup_ctx{lookup_config, registry, nullptr, false};
    TrainedMethod t = train_method("temporal_lookup", set, sensors, lookup_ctx, lookup_text);
    write_model_file(std::string(argv[1]) + "/temporal_lookup.mtm", t.file);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_model_seed: %s\n", e.what());
    return 1;
  }
  return 0;
}
