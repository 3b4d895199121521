// manitrack-evaluate: train each method per fold of a split, run it on the fold's test
// sequences and write the paper's Table 1, classification rates and confusion matrices.
//
//   manitrack-evaluate --config share/configs/default.ini --split bandai-10/take-6 \
//       --methods paper,default,nearest_neighbour,direct_regression --noise on --out results/
//
// The protocol lives in engine/evaluation (evaluate.hpp; the --methods grammar method_list.hpp,
// --idle-report idle_report.hpp), start-up in engine/app; this is options and printing.
#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "manitrack/app/command_line.hpp"
#include "manitrack/app/startup.hpp"
#include "manitrack/evaluation/idle_report.hpp"
#include "manitrack/evaluation/method_list.hpp"
#include "manitrack/sdk/error.hpp"

namespace po = boost::program_options;
using namespace manitrack;

int main(int argc, char** argv) {
  std::string config_path, split, methods_list, noise, out_dir, dropouts;
  std::vector<std::string> overrides, plugin_paths;
  std::uint64_t seed = 1;
  evaluation::IdleOptions idle;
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
      ("idle-threshold", po::value(&idle.threshold_deg)->default_value(idle.threshold_deg),
       "leading (trailing) frames within this many degrees per joint of their recording's first (last) frame "
       "are idle (0 = none); docs/evaluation.md")
      ("idle-gate", po::value(&idle.standing_gate_deg)->default_value(idle.standing_gate_deg),
       "...provided that first (last) frame is within this many degrees per joint of the standing pose y0")
      ("idle-report", "print how many test frames each idle threshold marks, and the distance of each "
                      "recording's first/last frame to the standing pose, then exit (no training)")
      ("jobs", po::value(&jobs)->default_value(1), "folds evaluated in parallel (each holds its fold in memory)")
      ("out", po::value(&out_dir)->required(), "directory for table.md, activities.csv, confusion.csv, report.json");
  return app::run_app("manitrack-evaluate", options, argc, argv, [&](const po::variables_map& vm) {
    const app::ConfigSession session = app::open_config(config_path, overrides, plugin_paths, &std::cerr);
    evaluation::EvaluateOptions eval = evaluation::evaluate_options(session.config, split, noise);
    eval.seed = seed;
    eval.idle = idle;
    eval.jobs = jobs;
    eval.log = &std::cerr;
    eval.progress = isatty(STDERR_FILENO) != 0;
    if (!dropouts.empty()) eval.dropouts = data::parse_dropouts(dropouts, eval.sensor_names, seed);
    eval.command = "manitrack-evaluate";
    for (int i = 1; i < argc; ++i) eval.command += std::string(" ") + argv[i];
    if (vm.count("idle-report")) {
      evaluation::write_idle_report(eval, std::cout);
      return 0;
    }
    const std::vector<evaluation::MethodSpec> methods =
        evaluation::parse_method_list(methods_list, config_path, session.config, overrides);
    // Every problem of every column at once, before any data are read or any method trains.
    std::vector<engine::LabelledConfig> checks;
    for (const auto& m : methods)
      checks.push_back({methods_list.empty() ? std::string() : "--methods item '" + m.label + "'", &m.config, m.method});
    engine::validate_configs(checks, *session.registry);
    const evaluation::Report report = evaluation::evaluate(methods, eval, *session.registry);
    evaluation::write_report_files(report, out_dir);
    evaluation::write_brief(report, std::cout);
    std::cout << "tables: " << (std::filesystem::path(out_dir) / "table.md").string()
              << " (also activities.csv, confusion.csv, report.json)\n";
    return 0;
  });
}
