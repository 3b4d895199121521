// The whole evaluation protocol behind manitrack-evaluate: for each fold of a split, load the
// fold once, compute y0 from its training recordings, train every method on the training
// part, run it on every test sequence and score it; collect one Report comparing all methods.
//
// The data (sensor set, observation, noise, frame rate) come from ONE config, the base
// config's [data] section, so every method in a report sees exactly the same frames. Each
// method may bring its own config for the rest (its components, [tracker], [model] method).
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "manitrack/data/dataset.hpp"
#include "manitrack/data/dropout.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/registry.hpp"
#include "manitrack/evaluation/report.hpp"

namespace manitrack::evaluation {

// One column of the report.
struct MethodSpec {
  std::string label;        // unique in a report
  std::string method;       // name in the method table (compound, nearest_neighbour, ...)
  engine::Config config;    // what its train function reads
  std::string config_path;  // for the report ("" when it is the base config)
};

// Resolves one item of --methods:
//   * a path ending in .ini                       -> that config, method = its [model] method
//   * a name N with <configs_dir>/N.ini present   -> that config (e.g. paper, default)
//   * a name in the method table                  -> that method trained with the base config
// `overrides` (--set) apply to every config. Throws manitrack::Error listing the configs and
// methods available otherwise.
MethodSpec resolve_method(const std::string& item, const engine::Config& base_config,
                          const std::string& configs_dir, const std::vector<std::string>& overrides);

// Expands a split or fold list: "bandai-10/take" -> its six folds, "bandai-10/take-6" -> itself,
// "a,b" -> both (each expanded). Throws for an unknown name (the data side's message).
std::vector<std::string> expand_folds(const std::string& split);

struct EvaluateOptions {
  std::vector<std::string> folds;    // fold names (expand_folds)
  data::FoldOptions fold_options;    // how recordings are built (base config [data] + --noise)
  std::string sensors_label;         // "noisy" / "clean", for the report
  IdleOptions idle;                  // idle-frame threshold
  std::vector<std::vector<std::string>> merged_groups = default_merged_groups();
  std::vector<std::string> standing_activities;  // y0 from these activities' clips (empty = automatic)
  int standing_lead_frames = 10;
  std::uint64_t seed = 1;            // sequence k of a fold runs with seed + k
  int jobs = 1;                      // folds evaluated in parallel (each holds its fold in memory)
  std::ostream* log = nullptr;       // one line per fold and method (nullptr = silent)
  bool progress = false;             // in-place progress lines on `log` (it is a terminal)
  std::string command;               // recorded in the report
  std::string split;                 // recorded in the report
  // Dropout scenarios (data/dropout.hpp): each trained method is also scored on the test
  // sequences with these cells missing, as extra report columns "<label> | <dropout>" after the
  // plain columns (all methods of one scenario together). The same cells for every method.
  std::vector<data::Dropout> dropouts;
  std::vector<std::string> sensor_names;  // the sensor set's names, in column order (for dropouts)
};

// The sensor names of a fold built with `options` (its sensors, else the source's default six).
std::vector<std::string> fold_sensor_names(const data::FoldOptions& options, const std::string& source = "bandai-2");

// Runs the protocol. Methods must be registered in the method table (the app calls
// register_compound_methods() and baselines::register_baseline_methods()).
Report evaluate(const std::vector<MethodSpec>& methods, const EvaluateOptions& options,
                const engine::PluginRegistry& registry);

}  // namespace manitrack::evaluation
