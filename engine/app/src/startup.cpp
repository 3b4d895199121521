#include "manitrack/app/startup.hpp"

#include <chrono>

#include <algorithm>
#include <iostream>
#include <map>
#include <sstream>

#include "manitrack/baselines/baselines.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::app {
namespace {

std::vector<std::string> message_lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);)
    if (!l.empty()) out.push_back(l);
  return out;
}

}  // namespace

void register_methods() {
  engine::register_compound_methods();
  baselines::register_baseline_methods();
}

ConfigSession open_config(const std::string& config_path, const std::vector<std::string>& sets,
                          const std::vector<std::string>& plugin_paths, std::ostream* log) {
  register_methods();
  ConfigSession s{engine::load_config(config_path, sets, log), nullptr};
  s.registry = std::make_unique<engine::PluginRegistry>(engine::registry_options(s.config, plugin_paths, log));
  return s;
}

ModelSession open_model(const std::string& model_path, const std::vector<std::string>& plugin_paths,
                        const std::vector<std::string>& runtime_sets, std::ostream* log, bool keep_state) {
  register_methods();
  const auto start = std::chrono::steady_clock::now();
  ModelSession s{engine::read_model_file(model_path), nullptr, nullptr};
  // The model's own plugin directories are the last resort (docs/plugins.md).
  s.registry = std::make_unique<engine::PluginRegistry>(
      engine::model_registry_options(s.model.config_text, plugin_paths, log));
  s.estimator = keep_state ? engine::load_estimator(s.model, *s.registry) : engine::take_estimator(s.model, *s.registry);
  s.load_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  apply_runtime_sets(*s.estimator, runtime_sets, *s.registry);
  if (s.estimator->sensor_dim() != static_cast<Eigen::Index>(s.model.sensors.columns.size())) {
    throw Error("model file '" + model_path + "' is inconsistent: its estimator reads " +
                std::to_string(s.estimator->sensor_dim()) + " sensor values, its sensor set has " +
                std::to_string(s.model.sensors.columns.size()) + " columns");
  }
  return s;
}

void apply_runtime_sets(engine::Estimator& estimator, const std::vector<std::string>& sets,
                        const engine::PluginRegistry& registry) {
  if (sets.empty()) return;
  const engine::Estimator::RuntimeOptions runtime = estimator.runtime_options();
  if (runtime.section.empty()) {
    throw Error("--set applies to the [tracker] of compound/global_manifold models; this model is '" +
                estimator.method() + "'");
  }
  std::vector<std::string> problems;
  engine::Config given;  // the valid assignments to the run-time section, with their origins
  std::map<std::string, std::string> values = runtime.values;
  for (const std::string& s : sets) {
    const auto eq = s.find('=');
    const auto dot = s.rfind('.', eq);
    if (eq == std::string::npos || dot == std::string::npos || s.substr(0, dot) != runtime.section) {
      problems.push_back("--set " + s + ": expected " + runtime.section + ".<key>=<value> (only the [" +
                         runtime.section + "] can change after training)");
      continue;
    }
    const std::string key = s.substr(dot + 1, eq - dot - 1), value = s.substr(eq + 1);
    const auto spec = std::find_if(runtime.parameters.begin(), runtime.parameters.end(),
                                   [&](const ParameterSpec& p) { return p.name == key; });
    if (value.empty()) {  // "tracker.key=": back to the declared default
      if (spec != runtime.parameters.end()) {
        values[key] = spec->default_value;
      } else {
        problems.push_back("--set " + s + ": unknown key '" + key + "' in [" + runtime.section + "]");
      }
      continue;
    }
    given.set_override(s);
  }
  // Unknown keys (with the nearest name) and bad values, each at its --set, all at once.
  try {
    engine::validate(given, registry, {engine::SectionSpec{runtime.section, runtime.parameters, ""}});
  } catch (const Error& e) {
    for (const std::string& l : message_lines(e.what())) problems.push_back(l);
  }
  if (!problems.empty()) {
    std::string message;
    for (const auto& p : problems) message += (message.empty() ? "" : "\n") + p;
    throw Error(message);
  }
  for (const auto& [key, entry] : given.section(runtime.section)) values[key] = entry.value;
  estimator.set_runtime_options(resolve_parameters(runtime.parameters, values, "--set"));
}

}  // namespace manitrack::app
