// manitrack-evaluate: train each method per fold of a split, run it on the fold's test
// sequences and write the paper's Table 1, classification rates and confusion matrices.
//
//   manitrack-evaluate --config share/configs/default.ini --split bandai-10/take-6 \
//       --methods paper,default,nearest_neighbour,direct_regression --noise on --out results/
//
// The protocol lives in engine/evaluation (evaluate.hpp); this is options and printing.
#include <unistd.h>

#include <algorithm>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <boost/filesystem.hpp>
#include <boost/program_options.hpp>

#include "manitrack/engine/io.hpp"
#include "manitrack/baselines/baselines.hpp"
#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/registry.hpp"
#include "manitrack/engine/train.hpp"
#include "manitrack/engine/compound_model.hpp"
#include "manitrack/evaluation/evaluate.hpp"
#include "manitrack/evaluation/run.hpp"
#include "manitrack/sdk/error.hpp"

namespace po = boost::program_options;
namespace fs = boost::filesystem;
using namespace manitrack;

int main(int argc, char** argv) {
  std::string config_path, split, methods_list, noise, out_dir, dropouts;
  std::vector<std::string> overrides, plugin_paths;
  std::uint64_t seed = 1;
  double idle_threshold = evaluation::IdleOptions{}.threshold_deg;
  double idle_gate = evaluation::IdleOptions{}.standing_gate_deg;
  int jobs = 1;
  po::options_description options("manitrack-evaluate options");
  options.add_options()
      ("help,h", "print this help")
      ("config", po::value(&config_path), "base config (.ini): its [data] section builds the data for every "
                                          "method; methods named without a config use it entirely")
      ("split", po::value(&split)->required(), "split or fold(s): bandai-10/take (six folds), bandai-10/take-6, "
                                               "bandai-10/style, a,b,... (see docs/data.md)")
      ("methods", po::value(&methods_list), "comma-separated columns of the report: config names in the "
                                            "--config's folder (paper, default), .ini paths, or method names "
                                            "(nearest_neighbour, direct_regression, global_manifold, compound), "
                                            "each optionally with its own overrides: "
                                            "paper[tracker.smoothness_weight=0;dynamics.covariance=consecutive]; "
                                            "default: the --config alone")
      ("noise", po::value(&noise), "on|off: noisy or clean virtual sensors (default: the config's [data] noise)")
      ("dropouts", po::value(&dropouts), "also score every method with sensor values missing, one extra column "
                                        "per item: cells:P (each cell missing with probability P), "
                                        "sensor:NAME, sensor:A+B, sensor:each (docs/evaluation.md)")
      ("set", po::value(&overrides)->composing(), "section.key=value override applied to every config (repeatable)")
      ("plugin-path", po::value(&plugin_paths)->composing(), engine::kPluginPathHelp)
      ("seed", po::value(&seed)->default_value(1), "seed of the trackers (sequence k of a fold runs with seed + k)")
      ("idle-threshold", po::value(&idle_threshold)->default_value(idle_threshold),
       "leading (trailing) frames within this many degrees per joint of their recording's first (last) frame "
       "are idle (0 = none); docs/evaluation.md")
      ("idle-gate", po::value(&idle_gate)->default_value(idle_gate),
       "...provided that first (last) frame is within this many degrees per joint of the standing pose y0")
      ("idle-report", "print how many test frames each idle threshold marks, and the distance of each "
                      "recording's first/last frame to the standing pose, then exit (no training)")
      ("jobs", po::value(&jobs)->default_value(1), "folds evaluated in parallel (each holds its fold in memory)")
      ("out", po::value(&out_dir)->required(), "directory for table.md, activities.csv, confusion.csv, report.json");
  manitrack::io::install_signal_cleanup();  // an interrupted run leaves no temporary table behind
  try {
    po::variables_map vm;
    po::store(po::parse_command_line(argc, argv, options), vm);
    if (vm.count("help")) {
      std::cout << options << "\n";
      return 0;
    }
    po::notify(vm);

    engine::register_compound_methods();
    baselines::register_baseline_methods();
    const engine::Config base = engine::load_config(config_path, overrides, &std::cerr);
    const engine::PluginRegistry registry(engine::registry_options(base, plugin_paths, &std::cerr));

    evaluation::EvaluateOptions eval;
    eval.split = split;
    eval.folds = evaluation::expand_folds(split);
    eval.fold_options = engine::fold_options(engine::section_values(base, engine::data_section()));
    if (!noise.empty()) {
      if (noise != "on" && noise != "off")
        throw Error("--noise: expected 'on' or 'off', found '" + noise + "'.");
      eval.fold_options.noise.enabled = noise == "on";
    }
    eval.sensors_label = eval.fold_options.noise.enabled ? "noisy" : "clean";
    const engine::TrainOptions train = engine::TrainOptions::from(engine::section_values(base, engine::train_section()));
    eval.standing_activities = train.standing_activities;
    eval.standing_lead_frames = train.standing_lead_frames;
    eval.idle.threshold_deg = idle_threshold;
    eval.idle.standing_gate_deg = idle_gate;
    eval.seed = seed;
    eval.jobs = jobs;
    eval.log = &std::cerr;
    eval.progress = isatty(STDERR_FILENO) != 0;
    eval.sensor_names = evaluation::fold_sensor_names(eval.fold_options);
    if (!dropouts.empty()) eval.dropouts = data::parse_dropouts(dropouts, eval.sensor_names, seed);
    std::ostringstream command;
    for (int i = 0; i < argc; ++i) command << (i ? " " : "") << (i == 0 ? "manitrack-evaluate" : argv[i]);
    eval.command = command.str();

    if (vm.count("idle-report")) {
      // Needs eval.idle, set above.
      const std::vector<double> thresholds = {1, 2, 3, 4, 5, 6, 8};
      for (const std::string& fold_name : eval.folds) {
        const data::Fold fold = data::load_fold(fold_name, eval.fold_options);
        engine::StandingPoseOptions standing;
        standing.activities = eval.standing_activities;
        standing.lead_frames = eval.standing_lead_frames;
        const Eigen::VectorXd y0 = engine::standing_pose(fold.train, standing).pose;
        const evaluation::IdleStatistics st = evaluation::idle_statistics(fold, y0, thresholds, eval.idle);
        const auto quartiles = [](Eigen::VectorXd v) {
          std::sort(v.data(), v.data() + v.size());
          std::ostringstream o;
          o.precision(3);
          if (v.size() > 0)
            o << "min " << v[0] << ", quartiles " << v[v.size() / 4] << " / " << v[v.size() / 2] << " / "
              << v[3 * v.size() / 4] << ", max " << v[v.size() - 1];
          return o.str();
        };
        std::cout << fold_name << ": distance to y0 (deg per joint) of each recording's\n  first frame: "
                  << quartiles(st.first_frame_distance) << "\n  last frame:  " << quartiles(st.last_frame_distance)
                  << "\n  closest:     " << quartiles(st.min_distance) << "\n  idle share by threshold:";
        for (std::size_t k = 0; k < thresholds.size(); ++k)
          std::cout << " " << thresholds[k] << "°: " << static_cast<int>(1000 * st.idle_fraction[k] + 0.5) / 10.0 << "%";
        std::cout << "\n";
      }
      return 0;
    }
    // "--config my.ini" names a file in the working directory: its folder is ".", not "".
    const std::string configs_dir =
        config_path.empty() ? "share/configs"
                            : (fs::path(config_path).parent_path().empty() ? std::string(".")
                                                                           : fs::path(config_path).parent_path().string());
    std::vector<evaluation::MethodSpec> methods;
    if (methods_list.empty()) {
      if (config_path.empty()) throw Error("give --config, --methods, or both.");
      methods.push_back(evaluation::resolve_method(config_path, base, configs_dir, overrides));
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
      evaluation::MethodSpec spec = evaluation::resolve_method(name, base, configs_dir, item_overrides);
      if (open != std::string::npos) {
        spec.label = item;
        // A method name without a config takes the base config: apply the item's overrides to a copy.
        if (spec.config_path.empty())
          for (std::size_t k = overrides.size(); k < item_overrides.size(); ++k) spec.config.set_override(item_overrides[k]);
      }
      methods.push_back(std::move(spec));
    }

    // Every problem of every column at once, before any data are read or any method trains.
    std::vector<engine::LabelledConfig> checks;
    for (const auto& m : methods)
      checks.push_back({methods_list.empty() ? std::string() : "--methods item '" + m.label + "'", &m.config, m.method});
    engine::validate_configs(checks, registry);
    const evaluation::Report report = evaluation::evaluate(methods, eval, registry);
    evaluation::write_report_files(report, out_dir);
    evaluation::write_brief(report, std::cout);
    std::cout << "tables: " << (fs::path(out_dir) / "table.md").string() << " (also activities.csv, confusion.csv, "
              << "report.json)\n";
    manitrack::io::finish_stdout();
    return 0;
  } catch (const po::error& e) {
    std::cerr << "manitrack-evaluate: " << e.what() << "\n" << options << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "manitrack-evaluate: " << e.what() << "\n";
    return 1;
  }
}
