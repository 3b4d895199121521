// tracker-ablation: scores tracker variants of ONE trained compound model on a fold's test
// sequences without retraining (the [tracker] keys act at tracking time only). Used to tune
// share/configs/default.ini and to measure the accuracy cost of approximations.
//
//   build-*/bin/tracker-ablation --model m.mtm --split bandai-10/take-6 \
//       --variant "paper-tracker: smoothness_weight=1,switch_prior=literal" --variant "base:"
//
// The fold is rebuilt with the [data] section stored in the model, so test sensors match
// training (noise, observation kind).
#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <boost/program_options.hpp>

#include "manitrack/data/dataset.hpp"
#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/engine/registry.hpp"
#include "manitrack/engine/train.hpp"
#include "manitrack/evaluation/run.hpp"
#include "manitrack/sdk/error.hpp"

namespace po = boost::program_options;
using namespace manitrack;
using namespace manitrack::engine;

int main(int argc, char** argv) {
  std::string model_path, split;
  std::vector<std::string> variants, component_sets;
  std::uint64_t seed = 1;
  std::size_t max_sequences = 0;
  po::options_description options("tracker-ablation options");
  options.add_options()("help,h", "help")("model", po::value(&model_path)->required(), "compound model file")(
      "split", po::value(&split)->required(), "fold, e.g. bandai-10/take-6")(
      "variant", po::value(&variants)->composing(), "\"name: key=value,key=value\" ([tracker] keys), repeatable")(
      "seed", po::value(&seed), "tracker seed (sequence k runs with seed + k)")(
      "max-sequences", po::value(&max_sequences), "score only the first N test sequences (0 = all)")(
      "component-set", po::value(&component_sets)->composing(),
      "role.key=value: replace a stored plugin parameter on load, e.g. pose_regressor.evaluation=exact");
  try {
    po::variables_map vm;
    po::store(po::parse_command_line(argc, argv, options), vm);
    if (vm.count("help")) {
      std::cout << options << "\n";
      return 0;
    }
    po::notify(vm);
    register_compound_methods();
    const ModelFile file = read_model_file(model_path);
    const PluginRegistry registry;
    CompoundModel::ParameterOverrides overrides;
    for (const auto& a : component_sets) {
      const auto eq = a.find('='), dot = a.rfind('.', eq);
      if (eq == std::string::npos || dot == std::string::npos) throw Error("--component-set '" + a + "': expected role.key=value");
      overrides[a.substr(0, dot)][a.substr(dot + 1, eq - dot - 1)] = a.substr(eq + 1);
    }
    std::unique_ptr<CompoundEstimator> base = CompoundEstimator::load(file.estimator, registry, overrides);
    CompoundEstimator* compound = base.get();
    const Config trained_with = Config::from_string(file.config_text, model_path + " (stored config)");
    const data::FoldOptions fold_opts = fold_options(section_values(trained_with, data_section()));
    std::fprintf(stderr, "loading %s (noise %s)...\n", split.c_str(), fold_opts.noise.enabled ? "on" : "off");
    data::Fold fold = data::load_fold(split, fold_opts);
    if (max_sequences > 0 && fold.test.size() > max_sequences) fold.test.resize(max_sequences);
    const Eigen::VectorXd y0 = compound->model().standing_pose;
    if (variants.empty()) variants.push_back("stored:");
    const TrackerOptions stored = compound->options();
    std::printf("| variant | e_ang deg | e_dist mm | class non-idle | merged walks | frames/s |\n|---|---|---|---|---|---|\n");
    for (const std::string& v : variants) {
      const auto colon = v.find(':');
      const std::string name = v.substr(0, colon);
      std::map<std::string, std::string> given = stored.to_values().values();
      std::string rest = colon == std::string::npos ? "" : v.substr(colon + 1);
      std::size_t start = 0;
      while (start < rest.size()) {
        std::size_t end = rest.find(',', start);
        if (end == std::string::npos) end = rest.size();
        std::string kv = rest.substr(start, end - start);
        const auto b = kv.find_first_not_of(' ');
        if (b != std::string::npos) {
          kv = kv.substr(b);
          const auto eq = kv.find('=');
          if (eq == std::string::npos) throw Error("variant '" + name + "': expected key=value, found '" + kv + "'");
          given[kv.substr(0, eq)] = kv.substr(eq + 1);
        }
        start = end + 1;
      }
      compound->set_options(TrackerOptions::from(resolve_parameters(TrackerOptions::parameters(), given, "variant " + name)));
      const evaluation::Scoreboard board =
          evaluation::score_fold(fold, *compound, y0, evaluation::IdleOptions{}, evaluation::default_merged_groups(), seed);
      const evaluation::Summary s = board.summary();
      std::printf("| %s | %.2f | %.1f | %.1f%% | %.1f%% | %.0f |\n", name.c_str(), s.e_ang, s.e_dist,
                  100 * s.class_nonidle, 100 * s.merged_nonidle, s.frames_per_second);
      std::fflush(stdout);
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "tracker-ablation: " << e.what() << "\n";
    return 1;
  }
}
