// manitrack-track: model file + sensor CSV (file or stdin) -> per-frame estimates as CSV
// (docs/formats.md "Tracker output"). Start-up (model, plugins, --set checked all at once) is
// engine/app startup.hpp, the run itself track_run.hpp; this file declares the options.
#include <iostream>
#include <string>
#include <vector>

#include "manitrack/app/command_line.hpp"
#include "manitrack/app/startup.hpp"
#include "manitrack/app/track_run.hpp"

namespace po = boost::program_options;
using namespace manitrack;

int main(int argc, char** argv) {
  app::TrackRequest request;
  std::vector<std::string> sets, plugin_paths;
  bool offline = false;
  po::options_description options(
      "Usage: manitrack-track --model MODEL --sensors CSV|- [--out FILE] [--stream | --offline] [--seed N] [--set tracker.key=value]...\n\n"
      "Tracks activity and full-body pose from a sensor CSV (docs/formats.md \"Sensor CSV\") and writes\n"
      "one CSV line per frame (docs/formats.md \"Tracker output\") to --out or stdout.\n\nOptions");
  options.add_options()
      ("help,h", "print this help")
      ("model,m", po::value(&request.model_path), "model file written by manitrack-train")
      ("sensors,s", po::value(&request.sensors_path), "sensor CSV, or - for stdin")
      ("out,o", po::value(&request.out_path), "output CSV (default stdout); written to a temporary file and renamed")
      ("bvh", po::value(&request.bvh_path), "also write the estimated motion as BVH on the model's training skeleton "
                                            "(docs/formats.md \"Motion output (BVH)\")")
      ("mass", po::value(&request.mass_path), "also write the particle mass per activity and frame as CSV (compound "
                                              "models; docs/formats.md \"Particle mass\")")
      ("stream", po::bool_switch(&request.stream),
       "process line by line, flush each output line, report per-frame latency on stderr")
      ("seed", po::value(&request.seed), "random seed of the particle filter (default 1)")
      ("set", po::value(&sets)->composing(), "change a [tracker] value of the model, e.g. tracker.particles=800")
      ("offline", po::bool_switch(&offline),
       "recorded data: smooth over the whole file (= --set tracker.mode=offline; not with --stream)")
      ("plugin-path,p", po::value(&plugin_paths)->composing(), engine::kPluginPathHelp)
      ("quiet,q", po::bool_switch(&request.quiet), "no progress or summary on stderr");
  return app::run_app("manitrack-track", options, argc, argv, [&](const po::variables_map&) {
    if (request.model_path.empty() || request.sensors_path.empty())
      throw po::error("--model and --sensors are required");
    if (offline) sets.push_back("tracker.mode=offline");
    app::ModelSession session = app::open_model(request.model_path, plugin_paths, sets, &std::cerr);
    request.load_seconds = session.load_seconds;
    app::track(session.model, *session.estimator, request);
    return 0;
  });
}
