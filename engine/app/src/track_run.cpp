#include "manitrack/app/track_run.hpp"

#include "manitrack/app/latency.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <vector>

#include "manitrack/data/sensor_csv.hpp"
#include "manitrack/engine/estimate_csv.hpp"
#include "manitrack/engine/io.hpp"
#include "manitrack/report/motion_export.hpp"
#include "manitrack/report/particle_mass.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::app {
namespace {

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ",") + x;
  return s;
}

// The optional outputs beside the estimates (--bvh, --mass), fed frame by frame and written
// at the end.
struct SideOutputs {
  std::optional<report::MotionRecorder> motion;
  std::optional<report::ParticleMassRecorder> mass;
  const TrackRequest& request;

  SideOutputs(const engine::ModelFile& model, engine::Estimator& estimator, const TrackRequest& r,
              const std::string& input_name)
      : request(r) {
    // --bvh: refused before tracking when the model has no skeleton to write the motion on.
    if (!r.bvh_path.empty()) motion.emplace(model, r.model_path, input_name);
    if (!r.mass_path.empty() && !estimator.causal())
      throw Error("--mass records the online filter's particle mass frame by frame; it cannot be combined with "
                  "--offline ([tracker] mode = offline)");
    if (!r.mass_path.empty()) mass.emplace(estimator);
  }
  void add(const engine::FrameEstimate& est, const std::string& index_column, double index, long long frame) {
    if (motion) motion->add(est.pose, index_column, index);
    if (mass) mass->add(frame);
  }
  // The BVH text is made before anything is written, so that a failure leaves no output.
  void write() {
    if (motion) io::write_file_atomically(request.bvh_path, motion->bvh_text());
    if (mass) io::write_file_atomically(request.mass_path, mass->csv());
  }
};

// Only an error about the sensor set names the set the model expects; every other error is
// about the file itself and says so on its own.
template <class F>
auto naming_sensor_set(const engine::ModelFile& model, const std::string& model_path, F&& read) {
  try {
    return read();
  } catch (const data::SensorSetMismatch& e) {
    throw Error(std::string(e.what()) + "; the model '" + model_path + "' was trained for sensors " +
                join(model.sensors.sensor_names()) + " (" + data::observation_name(model.sensors.observation) + ")");
  }
}

std::string no_data_message(const std::string& input_name) {
  return input_name + ": no sensor has a value in any frame (every cell is empty or nan); "
                      "refusing to estimate activity and pose from no data";
}

void track_recorded(const engine::ModelFile& model, engine::Estimator& estimator, const TrackRequest& r,
                    const std::string& input_name, SideOutputs& side) {
  const std::vector<std::string> names = model.sensors.sensor_names();
  const data::SensorStream input = naming_sensor_set(model, r.model_path, [&] {
    return data::parse_sensor_csv(r.sensors_path == "-" ? io::read_stdin() : io::read_file(r.sensors_path, "sensor CSV"),
                                  input_name, names, model.sensors.observation);
  });
  if (input.observations.rows() == 0) throw Error(input_name + ": the sensor CSV has a header but no frames");
  if (!input.observations.array().isFinite().any()) throw Error(no_data_message(input_name));
  engine::EstimateCsv csv(model.activities, estimator.latent_dim(), estimator.pose_dim(), model.body);
  engine::ObservationGate gate(model.sensors.observation, estimator.sensor_dim());
  const bool tty = !r.quiet && ::isatty(STDERR_FILENO);
  estimator.reset(r.seed);
  engine::FrameEstimate est;
  std::string output = csv.header();
  const Eigen::Index n = input.observations.rows();
  const auto t0 = std::chrono::steady_clock::now();
  int reinitialised = 0;
  // Offline ([tracker] mode = offline): the whole recording at once, smoothed over time.
  std::vector<engine::FrameEstimate> smoothed;
  if (!estimator.causal()) estimator.estimate_sequence(input.observations, r.seed, smoothed);
  for (Eigen::Index t = 0; t < n; ++t) {
    if (estimator.causal()) {
      estimator.step(input.observations.row(t).transpose(), est);
    } else {
      est = smoothed[static_cast<std::size_t>(t)];
    }
    reinitialised += est.reinitialised;
    const int observed = gate.apply(input.observations.row(t).transpose(), est);
    const long long frame = input.index_column == "frame" ? input.frames[static_cast<std::size_t>(t)] : t;
    side.add(est, input.index_column, input.index[t], frame);
    csv.append(output, frame, observed, est);
    if (tty && (t % 200 == 0 || t + 1 == n)) {
      std::fprintf(stderr, "\rtracking frame %lld/%lld", static_cast<long long>(t + 1), static_cast<long long>(n));
    }
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (tty) std::fprintf(stderr, "\n");
  side.write();
  if (r.out_path.empty()) {
    io::write_stdout(output);
  } else {
    io::write_file_atomically(r.out_path, output);
  }
  if (!r.quiet) {
    char loaded[64] = "";
    if (r.load_seconds >= 0) std::snprintf(loaded, sizeof loaded, "; model loaded in %.3f s", r.load_seconds);
    std::fprintf(stderr, "tracked %lld frames with '%s in %.3f s (%.0f frames/s%s)%s%s\n", static_cast<long long>(n),
                 (estimator.method() + (estimator.wrapped() ? "' + [sensor_fit]" : "'")).c_str(), secs,
                 n / std::max(secs, 1e-9), loaded,
                 reinitialised ? ", re-initialised on " : "",
                 reinitialised ? (std::to_string(reinitialised) + " frame(s)").c_str() : "");
  }
}

void track_stream(const engine::ModelFile& model, engine::Estimator& estimator, const TrackRequest& r,
                  const std::string& input_name, SideOutputs& side) {
  if (!estimator.causal())
    throw Error("--stream needs an online tracker, and this one runs offline ([tracker] mode = offline smooths "
                "over the whole recording); add --set tracker.mode=online, or track a recorded file without --stream");
  engine::EstimateCsv csv(model.activities, estimator.latent_dim(), estimator.pose_dim(), model.body);
  engine::ObservationGate gate(model.sensors.observation, estimator.sensor_dim());
  estimator.reset(r.seed);
  std::ifstream file;
  std::istream* in = &std::cin;
  if (r.sensors_path != "-") {
    io::open_input(file, r.sensors_path, "sensor CSV");
    in = &file;
  }
  std::unique_ptr<io::AtomicOutput> out_file;
  if (!r.out_path.empty()) out_file = std::make_unique<io::AtomicOutput>(r.out_path);
  auto emit = [&](const std::string& text) {
    if (out_file) {
      out_file->write(text);
      out_file->flush();
    } else {
      io::write_stdout(text);
    }
  };
  const std::vector<std::string> names = model.sensors.sensor_names();
  data::SensorCsvReader reader = naming_sensor_set(model, r.model_path, [&]() -> data::SensorCsvReader {
    return data::SensorCsvReader(*in, input_name, names, model.sensors.observation);
  });
  emit(csv.header());
  LatencyHistogram latency, cpu;  // wall and CPU time per frame, in constant memory (latency.hpp)
  std::string row;
  data::SensorFrame frame;
  engine::FrameEstimate est;
  while (reader.read_line()) {
    const auto t0 = std::chrono::steady_clock::now();  // the work on a frame, not the wait for it
    const double cpu0 = thread_cpu_ms();
    reader.parse_line(frame);
    estimator.step(frame.observation, est);
    const int observed = gate.apply(frame.observation, est);
    const long long number = reader.index_column() == "frame" ? frame.frame : reader.frames_read() - 1;
    side.add(est, reader.index_column(), frame.index, number);
    row.clear();
    csv.append(row, number, observed, est);
    emit(row);
    latency.add(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    cpu.add(thread_cpu_ms() - cpu0);
  }
  if (reader.frames_read() == 0) throw Error(input_name + ": the sensor CSV has a header but no frames");
  // Streamed lines are out already (with sensors_observed 0 and confidence 0); the exit
  // status still says the sequence had no data, and an --out file is not kept.
  if (gate.frames_with_data() == 0) throw Error(no_data_message(input_name));
  side.write();
  if (out_file) out_file->commit();
  if (!r.quiet) {
    latency.report(stderr, "latency per frame");
    cpu.report(stderr, "CPU time per frame");
  }
}

}  // namespace

void track(const engine::ModelFile& model, engine::Estimator& estimator, const TrackRequest& request) {
  const std::string input_name = request.sensors_path == "-" ? std::string("<stdin>") : request.sensors_path;
  SideOutputs side(model, estimator, request, input_name);
  if (request.stream) {
    track_stream(model, estimator, request, input_name, side);
  } else {
    track_recorded(model, estimator, request, input_name, side);
  }
}

}  // namespace manitrack::app
