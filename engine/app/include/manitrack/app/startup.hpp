// The start-up sequence of the apps, once (manitrack-train, -track, -evaluate, -report):
// register the methods, compose the config (or read the model file), open the plugin
// registry, and validate everything the command line asked for before any data are read,
// reporting every problem at once (docs/config.md "Validation").
#pragma once

#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/estimator.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/engine/registry.hpp"

namespace manitrack::app {

// Every built-in method in the method table: compound and global_manifold (engine/tracking),
// nearest_neighbour and direct_regression (engine/baselines). Idempotent.
void register_methods();

// An app that trains from a config (train, evaluate): the config composed from --config and
// --set (notices of removed keys on `log`), and the registry of --plugin-path, the config's
// [plugins] path and the default directories (refusals on `log`). Nothing is validated yet:
// train validates its one config, evaluate every --methods item (validate_configs).
struct ConfigSession {
  engine::Config config;
  std::unique_ptr<engine::PluginRegistry> registry;
};
ConfigSession open_config(const std::string& config_path, const std::vector<std::string>& sets,
                          const std::vector<std::string>& plugin_paths, std::ostream* log);

// An app that runs a trained model (track, report): the model file, the registry (its
// --plugin-path, then the defaults, then the model's remembered plugin directories) and the
// estimator with `runtime_sets` applied (see apply_runtime_sets).
struct ModelSession {
  engine::ModelFile model;
  std::unique_ptr<engine::PluginRegistry> registry;
  std::unique_ptr<engine::Estimator> estimator;
  double load_seconds = 0;  // reading the file and making the estimator (wall clock)
};
// `keep_state`: false (tracking) moves the stored estimator state into the plugins
// (engine::take_estimator: no copy, model.estimator is left empty); true keeps model.estimator
// for readers of the archive such as the HTML report (engine::load_estimator copies it).
ModelSession open_model(const std::string& model_path, const std::vector<std::string>& plugin_paths,
                        const std::vector<std::string>& runtime_sets, std::ostream* log, bool keep_state = false);

// Applies "section.key=value" assignments to the estimator's run-time options
// (Estimator::runtime_options, the compound tracker's [tracker]) after checking all of them:
// an assignment that is malformed, names another section (only [tracker] can change after
// training), an unknown key or a bad value is a problem; every problem is reported at once,
// one line each, starting with "--set <assignment>" like train's validation. An empty value
// ("tracker.key=") restores the declared default.
void apply_runtime_sets(engine::Estimator& estimator, const std::vector<std::string>& sets,
                        const engine::PluginRegistry& registry);

}  // namespace manitrack::app
