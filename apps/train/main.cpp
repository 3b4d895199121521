// manitrack-train: config + data (a named fold's training part, or a manifest) -> model file.
// Start-up is engine/app (startup.hpp), training engine/model (session.hpp, train.hpp); this
// file declares the options and prints the summary.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "manitrack/app/command_line.hpp"
#include "manitrack/app/startup.hpp"
#include "manitrack/engine/session.hpp"
#include "manitrack/engine/train.hpp"

namespace po = boost::program_options;
using namespace manitrack;
using namespace manitrack::engine;

int main(int argc, char** argv) {
  std::string config_file, split, manifest, out;
  std::vector<std::string> sets, plugin_paths;
  bool quiet = false;
  po::options_description options(
      "Usage: manitrack-train --config FILE (--split FOLD | --manifest CSV) [--set section.key=value]... --out MODEL\n\n"
      "Trains the method of the config's [model] method on the training part of a named fold\n"
      "(e.g. bandai-10/take-6: takes 1-5 train) or on every recording of a manifest, and writes\n"
      "one model file. Data are read from $MANITRACK_DATA, else ../shared/data.\n\nOptions");
  options.add_options()
      ("help,h", "print this help")
      ("config,c", po::value(&config_file), "INI config (share/configs/default.ini, paper.ini, ...)")
      ("split,s", po::value(&split), "named fold whose training part is used, e.g. bandai-10/take-6")
      ("manifest,m", po::value(&manifest), "manifest CSV (file,subject,activity,take[,first,last]) instead of --split")
      ("set", po::value(&sets)->composing(), "override a config value, e.g. --set tracker.particles=800 (repeatable)")
      ("plugin-path,p", po::value(&plugin_paths)->composing(), kPluginPathHelp)
      ("out,o", po::value(&out), "model file to write (written to a temporary file, then renamed)")
      ("quiet,q", po::bool_switch(&quiet), "no progress or summary");
  return app::run_app("manitrack-train", options, argc, argv, [&](const po::variables_map&) {
    if (out.empty()) throw po::error("--out is required");
    if (split.empty() == manifest.empty()) throw po::error("give exactly one of --split and --manifest");
    const auto t0 = std::chrono::steady_clock::now();
    const app::ConfigSession session = app::open_config(config_file, sets, plugin_paths, &std::cerr);
    validate_configs({{"", &session.config}}, *session.registry);  // every problem at once, before any data
    const std::vector<SectionSpec> sections = config_sections(session.config, *session.registry);
    const std::string method = model_method(session.config);
    const data::FoldOptions fold_opts = fold_options(section_values(session.config, data_section()));
    if (!quiet) std::cerr << "loading " << (split.empty() ? manifest : split) << "...\n";
    data::Fold fold = split.empty() ? data::fold_from_manifest(manifest, fold_opts) : data::load_fold(split, fold_opts);
    fold.test.clear();  // only the training part is used
    const TrainingSet set = training_set(fold, fold_opts);
    const SensorSetup sensors = sensor_setup(fold.train.front(), fold_opts);
    validate(session.config, *session.registry, sections, set.activities);  // per-activity sections name real activities
    const std::string resolved = resolved_ini(session.config, *session.registry, sections, set.activities);
    TrainContext ctx{session.config, *session.registry, quiet ? nullptr : &std::cerr, !quiet && ::isatty(STDERR_FILENO)};
    write_model_file(out, train_method(method, set, sensors, ctx, resolved).file);
    if (!quiet) {
      Eigen::Index frames = 0;
      for (const auto& r : set.recordings) frames += r.poses.rows();
      const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::fprintf(stderr, "wrote %s: method %s, %zu activities, %zu recordings, %lld frames, %zu sensor columns, %.1f s\n",
                   out.c_str(), method.c_str(), set.activities.size(), set.recordings.size(),
                   static_cast<long long>(frames), sensors.columns.size(), secs);
    }
    return 0;
  });
}
