// manitrack-train: config + data (a named fold's training part, or a manifest) -> model file.
// Logic lives in the engine (session.hpp, train.hpp); this file parses options and prints.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <set>
#include <string>
#include <vector>

#include <boost/program_options.hpp>

#include "manitrack/baselines/baselines.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/engine/io.hpp"
#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/engine/registry.hpp"
#include "manitrack/engine/session.hpp"
#include "manitrack/engine/train.hpp"
#include "manitrack/sdk/error.hpp"

namespace po = boost::program_options;
using namespace manitrack;
using namespace manitrack::engine;

namespace {

// A manifest as a fold without test sequences; activities sorted by name.
data::Fold fold_from_manifest(const std::string& path, const data::FoldOptions& options) {
  data::LoadOptions load;
  load.fps = options.fps;
  std::vector<data::MotionFile> files = data::load_manifest(path, load);
  data::Fold fold;
  fold.name = path;
  std::set<std::string> names;
  for (const auto& f : files) names.insert(f.activity);
  fold.activities.assign(names.begin(), names.end());
  fold.train = data::make_recordings(files, options);
  return fold;
}

}  // namespace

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
  io::install_signal_cleanup();  // an interrupted run leaves no temporary model file behind
  try {
    po::variables_map vm;
    po::store(po::parse_command_line(argc, argv, options), vm);
    po::notify(vm);
    if (vm.count("help")) {
      std::cout << options << "\n";
      io::finish_stdout();
      return 0;
    }
    if (out.empty()) throw po::error("--out is required");
    if (split.empty() == manifest.empty()) throw po::error("give exactly one of --split and --manifest");
    const auto t0 = std::chrono::steady_clock::now();

    register_compound_methods();
    baselines::register_baseline_methods();
    Config config = load_config(config_file, sets, &std::cerr);
    const PluginRegistry registry(registry_options(config, plugin_paths, &std::cerr));
    // Every problem of the config at once, before any data are read.
    validate_configs({{"", &config}}, registry);
    const std::vector<SectionSpec> sections = config_sections(config, registry);
    const std::string method = model_method(config);

    const data::FoldOptions fold_opts = fold_options(section_values(config, data_section()));
    const bool tty = !quiet && ::isatty(STDERR_FILENO);
    if (!quiet) std::cerr << "loading " << (split.empty() ? manifest : split) << "...\n";
    data::Fold fold = split.empty() ? fold_from_manifest(manifest, fold_opts) : data::load_fold(split, fold_opts);
    fold.test.clear();  // only the training part is used
    const TrainingSet set = training_set(fold, fold_opts);
    const SensorSetup sensors = sensor_setup(fold.train.front(), fold_opts);
    validate(config, registry, sections, set.activities);  // per-activity sections name real activities
    const std::string resolved = resolved_ini(config, registry, sections, set.activities);

    TrainContext ctx{config, registry, quiet ? nullptr : &std::cerr, tty};
    TrainedMethod trained = train_method(method, set, sensors, ctx, resolved);
    write_model_file(out, trained.file);

    if (!quiet) {
      Eigen::Index frames = 0;
      for (const auto& r : set.recordings) frames += r.poses.rows();
      const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::fprintf(stderr, "wrote %s: method %s, %zu activities, %zu recordings, %lld frames, %zu sensor columns, %.1f s\n",
                   out.c_str(), method.c_str(), set.activities.size(), set.recordings.size(),
                   static_cast<long long>(frames), sensors.columns.size(), secs);
    }
    return 0;
  } catch (const po::error& e) {
    std::cerr << "manitrack-train: " << e.what() << "\n" << options << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "manitrack-train: " << e.what() << "\n";
    return 1;
  }
}
