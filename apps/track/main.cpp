// manitrack-track: model file + sensor CSV (file or stdin) -> per-frame estimates as CSV
// (docs/formats.md "Tracker output"). Logic lives in the engine (model_file.hpp,
// compound_estimator.hpp, estimate_csv.hpp); this file parses options, reads, writes.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <boost/program_options.hpp>

#include "manitrack/baselines/baselines.hpp"
#include "manitrack/data/sensor_csv.hpp"
#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/estimate_csv.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/engine/registry.hpp"
#include "manitrack/report/motion_export.hpp"
#include "manitrack/report/particle_mass.hpp"
#include "manitrack/sdk/error.hpp"

namespace po = boost::program_options;
using namespace manitrack;
using namespace manitrack::engine;

namespace {

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ",") + x;
  return s;
}

// Applies --set tracker.key=value to a compound/global-manifold estimator.
void apply_tracker_overrides(Estimator& estimator, const std::vector<std::string>& sets) {
  if (sets.empty()) return;
  auto* compound = dynamic_cast<CompoundEstimator*>(&estimator);
  if (!compound) throw Error("--set applies to the [tracker] of compound/global_manifold models; this model is '" +
                             estimator.method() + "'");
  std::map<std::string, std::string> given = compound->options().to_values().values();
  for (const auto& s : sets) {
    const auto eq = s.find('=');
    const auto dot = s.rfind('.', eq);
    if (eq == std::string::npos || dot == std::string::npos || s.substr(0, dot) != "tracker") {
      throw Error("--set '" + s + "': expected tracker.<key>=<value> (only the [tracker] can change after training)");
    }
    given[s.substr(dot + 1, eq - dot - 1)] = s.substr(eq + 1);
  }
  compound->set_options(TrackerOptions::from(resolve_parameters(TrackerOptions::parameters(), given, "--set")));
}

struct Latency {
  std::vector<double> ms;
  void report() const {
    if (ms.empty()) return;
    std::vector<double> s = ms;
    std::sort(s.begin(), s.end());
    auto q = [&](double p) { return s[std::min(s.size() - 1, static_cast<std::size_t>(p * (s.size() - 1) + 0.5))]; };
    std::fprintf(stderr, "latency per frame over %zu frames: median %.3f ms, p99 %.3f ms, max %.3f ms\n", s.size(),
                 q(0.5), q(0.99), s.back());
  }
};

}  // namespace

int main(int argc, char** argv) {
  std::string model_path, sensors_path, out_path, bvh_path, mass_path;
  std::vector<std::string> sets;
  std::vector<std::string> plugin_paths;  // --plugin-path
  bool stream = false, quiet = false, offline = false;
  std::uint64_t seed = 1;
  po::options_description options(
      "Usage: manitrack-track --model MODEL --sensors CSV|- [--out FILE] [--stream | --offline] [--seed N] [--set tracker.key=value]...\n\n"
      "Tracks activity and full-body pose from a sensor CSV (docs/formats.md \"Sensor CSV\") and writes\n"
      "one CSV line per frame (docs/formats.md \"Tracker output\") to --out or stdout.\n\nOptions");
  options.add_options()
      ("help,h", "print this help")
      ("model,m", po::value(&model_path), "model file written by manitrack-train")
      ("sensors,s", po::value(&sensors_path), "sensor CSV, or - for stdin")
      ("out,o", po::value(&out_path), "output CSV (default stdout); written to a temporary file and renamed")
      ("bvh", po::value(&bvh_path), "also write the estimated motion as BVH on the model's training skeleton "
                                    "(docs/formats.md \"Motion output (BVH)\")")
      ("mass", po::value(&mass_path), "also write the particle mass per activity and frame as CSV (compound models; "
                                      "docs/formats.md \"Particle mass\")")
      ("stream", po::bool_switch(&stream),
       "process line by line, flush each output line, report per-frame latency on stderr")
      ("seed", po::value(&seed), "random seed of the particle filter (default 1)")
      ("set", po::value(&sets)->composing(), "change a [tracker] value of the model, e.g. tracker.particles=800")
      ("offline", po::bool_switch(&offline),
       "recorded data: smooth over the whole file (= --set tracker.mode=offline; not with --stream)")
      ("plugin-path,p", po::value(&plugin_paths)->composing(), kPluginPathHelp)
      ("quiet,q", po::bool_switch(&quiet), "no progress or summary on stderr");
  std::string partial;  // stream mode: an output file being written, removed on failure
  try {
    po::variables_map vm;
    po::store(po::parse_command_line(argc, argv, options), vm);
    po::notify(vm);
    if (vm.count("help")) {
      std::cout << options << "\n";
      return 0;
    }
    if (model_path.empty() || sensors_path.empty()) throw po::error("--model and --sensors are required");

    register_compound_methods();
    baselines::register_baseline_methods();
    const ModelFile model = read_model_file(model_path);
    // The model's own plugin directories are the last resort (docs/plugins.md).
    const PluginRegistry registry(model_registry_options(model.config_text, plugin_paths, &std::cerr));
    std::unique_ptr<Estimator> estimator = load_estimator(model, registry);
    if (offline) sets.push_back("tracker.mode=offline");
    apply_tracker_overrides(*estimator, sets);
    // --bvh: refused before tracking when the model has no skeleton to write the motion on.
    std::optional<report::MotionRecorder> motion;
    if (!bvh_path.empty()) motion.emplace(model, model_path, sensors_path == "-" ? std::string("<stdin>") : sensors_path);
    std::optional<report::ParticleMassRecorder> mass;
    if (!mass_path.empty() && !estimator->causal())
      throw Error("--mass records the online filter's particle mass frame by frame; it cannot be combined with "
                  "--offline ([tracker] mode = offline)");
    if (!mass_path.empty()) mass.emplace(*estimator);
    if (estimator->sensor_dim() != static_cast<Eigen::Index>(model.sensors.columns.size())) {
      throw Error("model file '" + model_path + "' is inconsistent: its estimator reads " +
                  std::to_string(estimator->sensor_dim()) + " sensor values, its sensor set has " +
                  std::to_string(model.sensors.columns.size()) + " columns");
    }
    const std::vector<std::string> names = model.sensors.sensor_names();
    const std::string input_name = sensors_path == "-" ? std::string("<stdin>") : sensors_path;
    // Every sensor-CSV error is prefixed with the sensor set the model expects, so a stream for
    // another sensor set is recognisable as such.
    const std::string expectation = "the model '" + model_path + "' was trained for sensors " + join(names) + " (" +
                                    data::observation_name(model.sensors.observation) + "): ";
    EstimateCsv csv(model.activities, estimator->latent_dim(), estimator->pose_dim(), model.body);
    const bool tty = !quiet && ::isatty(STDERR_FILENO);
    estimator->reset(seed);
    FrameEstimate est;

    if (!stream) {
      std::string text;
      if (sensors_path == "-") {
        std::ostringstream buf;
        buf << std::cin.rdbuf();
        text = buf.str();
      } else {
        std::ifstream in(sensors_path, std::ios::binary);
        if (!in) throw Error(sensors_path + ": cannot open sensor CSV");
        std::ostringstream buf;
        buf << in.rdbuf();
        text = buf.str();
      }
      data::SensorStream input;
      try {
        input = data::parse_sensor_csv(text, input_name, names, model.sensors.observation);
      } catch (const Error& e) {
        throw Error(expectation + e.what());
      }
      if (input.observations.rows() == 0) throw Error(input_name + ": the sensor CSV has a header but no frames");
      std::string output = csv.header();
      const Eigen::Index n = input.observations.rows();
      const auto t0 = std::chrono::steady_clock::now();
      int reinitialised = 0;
      // Offline ([tracker] mode = offline): the whole recording at once, smoothed over time.
      std::vector<FrameEstimate> smoothed;
      if (!estimator->causal()) estimator->estimate_sequence(input.observations, seed, smoothed);
      for (Eigen::Index t = 0; t < n; ++t) {
        if (estimator->causal()) {
          estimator->step(input.observations.row(t).transpose(), est);
        } else {
          est = smoothed[static_cast<std::size_t>(t)];
        }
        reinitialised += est.reinitialised;
        if (motion) motion->add(est.pose, input.index_column, input.index[t]);
        const long long frame = input.index_column == "frame" ? static_cast<long long>(input.index[t]) : t;
        if (mass) mass->add(frame);
        csv.append(output, frame, est);
        if (tty && (t % 200 == 0 || t + 1 == n)) {
          std::fprintf(stderr, "\rtracking frame %lld/%lld", static_cast<long long>(t + 1), static_cast<long long>(n));
        }
      }
      const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (tty) std::fprintf(stderr, "\n");
      // The BVH text is made before anything is written, so that a failure leaves no output.
      if (motion) write_file_atomically(bvh_path, motion->bvh_text());
      if (mass) write_file_atomically(mass_path, mass->csv());
      if (out_path.empty()) {
        std::cout << output << std::flush;
      } else {
        write_file_atomically(out_path, output);
      }
      if (!quiet) {
        std::fprintf(stderr, "tracked %lld frames with '%s' in %.3f s (%.0f frames/s)%s%s\n", static_cast<long long>(n),
                     estimator->method().c_str(), secs, n / std::max(secs, 1e-9),
                     reinitialised ? ", re-initialised on " : "",
                     reinitialised ? (std::to_string(reinitialised) + " frame(s)").c_str() : "");
      }
      return 0;
    }

    // --stream: one line in, one line out, flushed.
    if (!estimator->causal())
      throw Error("--stream needs an online tracker, and this one runs offline ([tracker] mode = offline smooths "
                  "over the whole recording); add --set tracker.mode=online, or track a recorded file without --stream");
    std::ifstream file;
    std::istream* in = &std::cin;
    if (sensors_path != "-") {
      file.open(sensors_path, std::ios::binary);
      if (!file) throw Error(sensors_path + ": cannot open sensor CSV");
      in = &file;
    }
    std::ofstream out_file;
    std::ostream* out = &std::cout;
    if (!out_path.empty()) {
      partial = out_path + ".tmp-" + std::to_string(::getpid());
      out_file.open(partial, std::ios::binary | std::ios::trunc);
      if (!out_file) throw Error("cannot write '" + partial + "'");
      out = &out_file;
    }
    std::string line, header;
    int line_no = 0;
    while (header.empty() && std::getline(*in, line)) {
      ++line_no;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.find_first_not_of(" \t") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') continue;
      header = line;
    }
    if (header.empty()) throw Error(expectation + input_name + ":1:1: empty sensor CSV; expected a header line");
    try {
      data::parse_sensor_csv(header + "\n", input_name, names, model.sensors.observation);
    } catch (const Error& e) {
      throw Error(expectation + e.what());
    }
    *out << csv.header() << std::flush;
    Latency latency;
    std::string row;
    long long frames = 0;
    while (std::getline(*in, line)) {
      ++line_no;
      const auto t0 = std::chrono::steady_clock::now();
      if (!line.empty() && line.back() == '\r') line.pop_back();
      const auto first = line.find_first_not_of(" \t");
      if (first == std::string::npos || line[first] == '#') continue;
      data::SensorStream one;
      try {
        one = data::parse_sensor_csv(header + "\n" + line + "\n", input_name, names, model.sensors.observation);
      } catch (const Error& e) {
        // The parser saw this line as line 2 of a two-line text; name the real line.
        std::string msg = e.what();
        const std::string seen = input_name + ":2:";
        if (msg.compare(0, seen.size(), seen) == 0) msg = input_name + ":" + std::to_string(line_no) + ":" + msg.substr(seen.size());
        throw Error(expectation + msg);
      }
      estimator->step(one.observations.row(0).transpose(), est);
      if (motion) motion->add(est.pose, one.index_column, one.index[0]);
      if (mass) mass->add(one.index_column == "frame" ? static_cast<long long>(one.index[0]) : frames);
      row.clear();
      csv.append(row, one.index_column == "frame" ? static_cast<long long>(one.index[0]) : frames, est);
      *out << row << std::flush;
      ++frames;
      latency.ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    if (frames == 0) throw Error(input_name + ": the sensor CSV has a header but no frames");
    if (motion) write_file_atomically(bvh_path, motion->bvh_text());
    if (mass) write_file_atomically(mass_path, mass->csv());
    if (!partial.empty()) {
      out_file.close();
      if (std::rename(partial.c_str(), out_path.c_str()) != 0) throw Error("cannot rename '" + partial + "' to '" + out_path + "'");
      partial.clear();
    }
    if (!quiet) latency.report();
    return 0;
  } catch (const po::error& e) {
    std::cerr << "manitrack-track: " << e.what() << "\n" << options << "\n";
    return 2;
  } catch (const std::exception& e) {
    if (!partial.empty()) std::remove(partial.c_str());
    std::cerr << "manitrack-track: " << e.what() << "\n";
    return 1;
  }
}
