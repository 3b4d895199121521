#include "manitrack/evaluation/method_list.hpp"

#include <filesystem>
#include <sstream>

#include "manitrack/engine/train.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::evaluation {

std::string configs_folder(const std::string& config_path) {
  if (config_path.empty()) return "share/configs";
  // "--config my.ini" names a file in the working directory: its folder is ".", not "".
  const std::filesystem::path parent = std::filesystem::path(config_path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

std::vector<MethodSpec> parse_method_list(const std::string& methods_list, const std::string& config_path,
                                          const engine::Config& base, const std::vector<std::string>& overrides) {
  const std::string configs_dir = configs_folder(config_path);
  std::vector<MethodSpec> methods;
  if (methods_list.empty()) {
    if (config_path.empty()) throw Error("give --config, --methods, or both.");
    methods.push_back(resolve_method(config_path, base, configs_dir, overrides));
    return methods;
  }
  // Items are split at commas outside brackets: "paper[tracker.smoothness_weight=0;...]" is
  // one item, a config or method with its own overrides (for ablation columns).
  std::vector<std::string> items;
  int depth = 0;
  std::string current;
  for (char c : methods_list + ",") {
    depth += c == '[' ? 1 : c == ']' ? -1 : 0;
    if (c == ',' && depth == 0) {
      if (!current.empty()) items.push_back(current);
      current.clear();
    } else {
      current += c;
    }
  }
  if (depth != 0) throw Error("--methods: unbalanced [ ] in '" + methods_list + "'.");
  for (const std::string& item : items) {
    const auto open = item.find('[');
    std::vector<std::string> item_overrides = overrides;
    std::string name = item;
    if (open != std::string::npos) {
      if (item.back() != ']') throw Error("--methods: '" + item + "' must end with ']' after its overrides.");
      name = item.substr(0, open);
      std::stringstream assignments(item.substr(open + 1, item.size() - open - 2));
      for (std::string a; std::getline(assignments, a, ';');)
        if (!a.empty()) item_overrides.push_back(a);
    }
    MethodSpec spec = resolve_method(name, base, configs_dir, item_overrides);
    if (open != std::string::npos) {
      spec.label = item;
      // A method name without a config takes the base config: apply the item's overrides to a copy.
      if (spec.config_path.empty())
        for (std::size_t k = overrides.size(); k < item_overrides.size(); ++k) spec.config.set_override(item_overrides[k]);
    }
    methods.push_back(std::move(spec));
  }
  return methods;
}

EvaluateOptions evaluate_options(const engine::Config& base, const std::string& split, const std::string& noise) {
  EvaluateOptions eval;
  eval.split = split;
  eval.folds = expand_folds(split);
  eval.fold_options = engine::fold_options(engine::section_values(base, engine::data_section()));
  if (!noise.empty()) {
    if (noise != "on" && noise != "off") throw Error("--noise: expected 'on' or 'off', found '" + noise + "'.");
    eval.fold_options.noise.enabled = noise == "on";
  }
  eval.sensors_label = eval.fold_options.noise.enabled ? "noisy" : "clean";
  const engine::TrainOptions train = engine::TrainOptions::from(engine::section_values(base, engine::train_section()));
  eval.standing_activities = train.standing_activities;
  eval.standing_lead_frames = train.standing_lead_frames;
  eval.sensor_names = fold_sensor_names(eval.fold_options);
  return eval;
}

}  // namespace manitrack::evaluation
