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
#include "manitrack/engine/io.hpp"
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
  io::install_signal_cleanup();  // an interrupted run leaves no temporary output behind
  try {
    po::variables_map vm;
    po::store(po::parse_command_line(argc, argv, options), vm);
    po::notify(vm);
    if (vm.count("help")) {
      std::cout << options << "\n";
      io::finish_stdout();
      return 0;
    }
    if (model_path.empty() || sensors_path.empty()) throw po::error("--model and --sensors are required");

    register_compound_methods();
    baselines::register_baseline_methods();
    const auto load_start = std::chrono::steady_clock::now();
    ModelFile model = read_model_file(model_path);
    // The model's own plugin directories are the last resort (docs/plugins.md).
    const PluginRegistry registry(model_registry_options(model.config_text, plugin_paths, &std::cerr));
    std::unique_ptr<Estimator> estimator = take_estimator(model, registry);  // model.estimator is moved out
    const double load_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - load_start).count();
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
    // Only an error about the sensor set names the set the model expects; every other error is
    // about the file itself and says so on its own.
    auto parse = [&](const std::string& text) {
      try {
        return data::parse_sensor_csv(text, input_name, names, model.sensors.observation);
      } catch (const data::SensorSetMismatch& e) {
        throw Error(std::string(e.what()) + "; the model '" + model_path + "' was trained for sensors " + join(names) +
                    " (" + data::observation_name(model.sensors.observation) + ")");
      }
    };
    auto frame_of = [](const data::SensorStream& in, Eigen::Index t, long long row) {
      return in.index_column == "frame" ? in.frames[static_cast<std::size_t>(t)] : row;
    };
    EstimateCsv csv(model.activities, estimator->latent_dim(), estimator->pose_dim(), model.body);
    ObservationGate gate(model.sensors.observation, estimator->sensor_dim());
    const bool tty = !quiet && ::isatty(STDERR_FILENO);
    estimator->reset(seed);
    FrameEstimate est;
    const std::string no_data = input_name + ": no sensor has a value in any frame (every cell is empty or nan); "
                                "refusing to estimate activity and pose from no data";

    if (!stream) {
      const data::SensorStream input =
          parse(sensors_path == "-" ? io::read_stdin() : io::read_file(sensors_path, "sensor CSV"));
      if (input.observations.rows() == 0) throw Error(input_name + ": the sensor CSV has a header but no frames");
      if (!input.observations.array().isFinite().any()) throw Error(no_data);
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
        const int observed = gate.apply(input.observations.row(t).transpose(), est);
        const long long frame = frame_of(input, t, t);
        if (motion) motion->add(est.pose, input.index_column, input.index[t]);
        if (mass) mass->add(frame);
        csv.append(output, frame, observed, est);
        if (tty && (t % 200 == 0 || t + 1 == n)) {
          std::fprintf(stderr, "\rtracking frame %lld/%lld", static_cast<long long>(t + 1), static_cast<long long>(n));
        }
      }
      const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (tty) std::fprintf(stderr, "\n");
      // The BVH text is made before anything is written, so that a failure leaves no output.
      if (motion) io::write_file_atomically(bvh_path, motion->bvh_text());
      if (mass) io::write_file_atomically(mass_path, mass->csv());
      if (out_path.empty()) {
        io::write_stdout(output);
      } else {
        io::write_file_atomically(out_path, output);
      }
      if (!quiet) {
        std::fprintf(stderr, "tracked %lld frames with '%s' in %.3f s (%.0f frames/s; model loaded in %.3f s)%s%s\n",
                     static_cast<long long>(n), estimator->method().c_str(), secs, n / std::max(secs, 1e-9), load_seconds,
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
      io::open_input(file, sensors_path, "sensor CSV");
      in = &file;
    }
    std::unique_ptr<io::AtomicOutput> out_file;
    if (!out_path.empty()) out_file = std::make_unique<io::AtomicOutput>(out_path);
    auto emit = [&](const std::string& text) {
      if (out_file) {
        out_file->write(text);
        out_file->flush();
      } else {
        io::write_stdout(text);
      }
    };
    std::string line, header;
    int line_no = 0;
    while (header.empty() && std::getline(*in, line)) {
      ++line_no;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.find_first_not_of(" \t") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') continue;
      header = line;
    }
    if (header.empty()) throw Error(input_name + ":1:1: empty sensor CSV; expected a header line 'frame,<sensor>.pitch,...'");
    parse(header + "\n");
    emit(csv.header());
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
        one = parse(header + "\n" + line + "\n");
      } catch (const Error& e) {
        // The parser saw this line as line 2 of a two-line text; name the real line.
        std::string msg = e.what();
        const std::string seen = input_name + ":2:";
        if (msg.compare(0, seen.size(), seen) == 0) msg = input_name + ":" + std::to_string(line_no) + ":" + msg.substr(seen.size());
        throw Error(msg);
      }
      estimator->step(one.observations.row(0).transpose(), est);
      const int observed = gate.apply(one.observations.row(0).transpose(), est);
      if (motion) motion->add(est.pose, one.index_column, one.index[0]);
      if (mass) mass->add(frame_of(one, 0, frames));
      row.clear();
      csv.append(row, frame_of(one, 0, frames), observed, est);
      emit(row);
      ++frames;
      latency.ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    if (in->bad()) throw Error(input_name + ": read error after line " + std::to_string(line_no));
    if (frames == 0) throw Error(input_name + ": the sensor CSV has a header but no frames");
    // Streamed lines are out already (with sensors_observed 0 and confidence 0); the exit
    // status still says the sequence had no data, and an --out file is not kept.
    if (gate.frames_with_data() == 0) throw Error(no_data);
    if (motion) io::write_file_atomically(bvh_path, motion->bvh_text());
    if (mass) io::write_file_atomically(mass_path, mass->csv());
    if (out_file) out_file->commit();
    if (!quiet) latency.report();
    return 0;
  } catch (const po::error& e) {
    std::cerr << "manitrack-track: " << e.what() << "\n" << options << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "manitrack-track: " << e.what() << "\n";
    return 1;
  }
}
