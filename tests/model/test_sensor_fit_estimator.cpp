// [sensor_fit] around a trained method (engine/model sensor_fit_estimator.hpp): the online offset
// estimate, step == estimate_sequence, the adaptive gain's dead band, and the model file bringing
// the wrapper back. Real Bandai motion capture (the body model and the default six sensors).
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "../data/helpers.hpp"
#include "manitrack/baselines/baselines.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/engine/registry.hpp"
#include "manitrack/engine/sensor_fit_estimator.hpp"
#include "manitrack/engine/session.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack;
using namespace manitrack::engine;

namespace {

// Returns a fixed table of poses, one per step (the "method" whose output is fitted).
class TablePoses final : public Estimator {
 public:
  TablePoses(Eigen::MatrixXd poses, Eigen::Index sensor_dim, bool causal = true)
      : poses_(std::move(poses)), sensor_dim_(sensor_dim), causal_(causal) {}
  bool causal() const override { return causal_; }
  void estimate_sequence(const Eigen::Ref<const Eigen::MatrixXd>& s, std::uint64_t seed,
                         std::vector<FrameEstimate>& out) override {
    // An "offline" table runs its rows without step() (which an offline method refuses).
    reset(seed);
    out.resize(s.rows());
    for (Eigen::Index t = 0; t < s.rows(); ++t) next(out[t]);
  }
  std::string method() const override { return "table"; }
  const std::vector<std::string>& activities() const override { return activities_; }
  Eigen::Index sensor_dim() const override { return sensor_dim_; }
  Eigen::Index pose_dim() const override { return poses_.cols(); }
  void reset(std::uint64_t) override { t_ = 0; }
  void step(const Eigen::Ref<const Eigen::VectorXd>&, FrameEstimate& out) override {
    if (!causal_) throw manitrack::Error("offline table: use estimate_sequence");
    next(out);
  }
  void save(StateArchive&) const override {}

 private:
  void next(FrameEstimate& out) {
    out.activity = 0;
    out.confidence = 1;
    out.pose = poses_.row(std::min<Eigen::Index>(t_++, poses_.rows() - 1)).transpose();
  }
  Eigen::MatrixXd poses_;
  Eigen::Index sensor_dim_;
  bool causal_;
  Eigen::Index t_ = 0;
  std::vector<std::string> activities_{"wave"};
};

struct Clip {
  data::Recording rec;
  std::vector<data::SensorSpec> specs;
};

bool load_clip(Clip& c, const std::string& name = "wave-left-hand_normal_001") {
  const std::string root = test_data::real_data_root();
  if (root.empty()) return false;
  c.rec = data::make_recordings({data::load_motion_file(root + "/bandai-namco/dataset-2/data/dataset-2_" + name + ".bvh")},
                                data::FoldOptions{})[0];
  c.specs = data::skeleton_profile(c.rec.source).sensors;
  return true;
}

std::unique_ptr<Estimator> wrap(const Clip& c, const Eigen::MatrixXd& poses, SensorFitOptions o, bool causal = true) {
  return with_sensor_fit(std::make_unique<TablePoses>(poses, c.rec.sensors.cols(), causal), o, c.rec.body, c.specs,
                         data::Observation::PitchRoll);
}

std::vector<FrameEstimate> run(Estimator& e, const Eigen::MatrixXd& s) {
  std::vector<FrameEstimate> out(s.rows());
  e.reset(1);
  for (Eigen::Index t = 0; t < s.rows(); ++t) e.step(s.row(t).transpose(), out[t]);
  return out;
}

// A mounting offset per column: +3 degrees on every pitch, -2 on every roll.
Eigen::VectorXd constant_offset(const Clip& c) {
  Eigen::VectorXd offset(c.rec.sensors.cols());
  for (Eigen::Index j = 0; j < offset.size(); ++j) offset(j) = j % 2 ? -2.0 : 3.0;
  return offset;
}

// The clip whose sensors read its true poses with constant_offset added (false: no real data).
bool load_offset_clip(Clip& c, Eigen::VectorXd& offset, Eigen::MatrixXd& s) {
  if (!load_clip(c)) return false;
  offset = constant_offset(c);
  s = c.rec.sensors.rowwise() + offset.transpose();
  return true;
}

data::SensorPoseModel pose_model(const Clip& c) {
  return data::SensorPoseModel(c.rec.body, data::SensorModel(*c.rec.body, c.specs), data::Observation::PitchRoll);
}

// Largest reading gap (degrees, on the circle) between h(pose) and `s` over the last frames.
double worst_gap(const data::SensorPoseModel& m, const std::vector<FrameEstimate>& est, const Eigen::MatrixXd& s,
                 Eigen::Index from) {
  double worst = 0;
  for (Eigen::Index t = from; t < s.rows(); ++t) {
    const Eigen::VectorXd h = m.observe(est[t].pose);
    for (Eigen::Index j = 0; j < h.size(); ++j) worst = std::max(worst, std::abs(std::remainder(h(j) - s(t, j), 360.0)));
  }
  return worst;
}

}  // namespace

TEST_CASE("sensor_fit: the online offset estimate finds a constant mounting offset and the fit ignores it",
          "[sensor_fit]") {
  // The method knows the true pose; the sensors read it with a constant offset per column.
  Clip c;
  Eigen::VectorXd offset;
  Eigen::MatrixXd s;
  if (!load_offset_clip(c, offset, s)) {
    WARN("real data not found: skipped");
    return;
  }
  SensorFitOptions o;
  o.fraction = 1;
  auto fitted = wrap(c, c.rec.poses, o);
  const auto& wrapper = dynamic_cast<const SensorFitEstimator&>(*fitted);
  const std::vector<FrameEstimate> est = run(*fitted, s);
  const Eigen::VectorXd found = wrapper.sensor_offsets();
  // The forgetting mean with its prior pseudo-frames shrinks a constant offset c to c W / (W + P),
  // W = Σ_{k<N} λ^k (data/self_calibration.hpp).
  const double lambda = std::exp2(-1.0 / o.self_calibration_halflife);
  const double w = (1 - std::pow(lambda, static_cast<double>(s.rows()))) / (1 - lambda);
  const Eigen::VectorXd expected = offset * (w / (w + o.self_calibration_prior));
  INFO("offsets found: " << found.transpose() << "; expected " << expected.transpose());
  CHECK((found - expected).cwiseAbs().maxCoeff() < 0.05 * 3.0);
  const data::SensorPoseModel model = pose_model(c);
  // After the estimate settles, the fitted pose reads the clean sensors, not the offset ones.
  const Eigen::Index settled = s.rows() - 100;
  CHECK(worst_gap(model, est, c.rec.sensors, settled) < 1.0);

  o.self_calibration = false;
  auto raw = wrap(c, c.rec.poses, o);
  const std::vector<FrameEstimate> raw_est = run(*raw, s);
  CHECK(worst_gap(model, raw_est, s, settled) < 1e-6);  // follows the offset readings exactly
  CHECK(worst_gap(model, raw_est, c.rec.sensors, settled) > 1.5);
}

TEST_CASE("sensor_fit: step and estimate_sequence agree, activity and confidence are the method's", "[sensor_fit]") {
  Clip c;
  if (!load_clip(c)) {
    WARN("real data not found: skipped");
    return;
  }
  // The method lags 15 frames behind; the sensors read with noise.
  Eigen::MatrixXd lagged = c.rec.poses;
  for (Eigen::Index t = 15; t < lagged.rows(); ++t) lagged.row(t) = c.rec.poses.row(t - 15);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0, 2.0);
  Eigen::MatrixXd s = c.rec.sensors;
  for (Eigen::Index k = 0; k < s.size(); ++k) s(k) += noise(rng);
  SensorFitOptions o;
  o.fraction = 0.4;
  o.gain = SensorFitOptions::Gain::Adaptive;
  auto fitted = wrap(c, lagged, o);
  const std::vector<FrameEstimate> online = run(*fitted, s);
  std::vector<FrameEstimate> offline;
  fitted->estimate_sequence(s, 1, offline);
  REQUIRE(offline.size() == online.size());
  double moved = 0;
  for (std::size_t t = 0; t < online.size(); ++t) {
    CHECK(online[t].pose == offline[t].pose);
    CHECK(online[t].activity == 0);
    CHECK(online[t].confidence == 1);
    moved = std::max(moved, (online[t].pose - lagged.row(t).transpose()).norm());
  }
  CHECK(moved > 0.01);  // the fit did something
  // The lagging estimate's joint positions come closer to the truth.
  const Eigen::MatrixXd truth = c.rec.body->decode_positions(c.rec.poses);
  const Eigen::MatrixXd before = c.rec.body->decode_positions(lagged);
  Eigen::MatrixXd after_y(lagged.rows(), lagged.cols());
  for (Eigen::Index t = 0; t < lagged.rows(); ++t) after_y.row(t) = online[t].pose.transpose();
  const Eigen::MatrixXd after = c.rec.body->decode_positions(after_y);
  CHECK((after - truth).norm() < 0.9 * (before - truth).norm());
}

TEST_CASE("sensor_fit: offline_pass = two_sided calibrates an offline method's first frames from the later ones",
          "[sensor_fit]") {
  Clip c;
  Eigen::VectorXd offset;
  Eigen::MatrixXd s;
  if (!load_offset_clip(c, offset, s)) {
    WARN("real data not found: skipped");
    return;
  }
  const data::SensorPoseModel model = pose_model(c);
  SensorFitOptions o;
  o.fraction = 1;
  std::vector<FrameEstimate> forward, two_sided, causal_two_sided, causal_forward;
  wrap(c, c.rec.poses, o, false)->estimate_sequence(s, 1, forward);
  o.offline_pass = SensorFitOptions::OfflinePass::TwoSided;
  wrap(c, c.rec.poses, o, false)->estimate_sequence(s, 1, two_sided);
  // The first 20 frames: the forward pass has seen almost nothing and fits the offsets; the
  // two-sided one knows them from the rest of the recording (shrunk by its prior only).
  auto gap = [&](const std::vector<FrameEstimate>& est) {
    double sum = 0;
    for (Eigen::Index t = 0; t < 20; ++t)
      sum += (model.observe(est[t].pose) - c.rec.sensors.row(t).transpose()).cwiseAbs().mean();
    return sum / 20;
  };
  INFO("mean gap to the clean reading, frames 0-19: forward " << gap(forward) << ", two-sided " << gap(two_sided));
  CHECK(gap(two_sided) < 0.5 * gap(forward));
  CHECK(gap(two_sided) < 1.0);
  // A causal method's sequence stays its online estimates, whatever offline_pass says.
  wrap(c, c.rec.poses, o)->estimate_sequence(s, 1, causal_two_sided);
  o.offline_pass = SensorFitOptions::OfflinePass::Forward;
  wrap(c, c.rec.poses, o)->estimate_sequence(s, 1, causal_forward);
  for (std::size_t t = 0; t < causal_forward.size(); ++t) CHECK(causal_two_sided[t].pose == causal_forward[t].pose);
}

TEST_CASE("sensor_fit: the adaptive gain leaves an estimate whose residual is within the sensor noise",
          "[sensor_fit]") {
  Clip c;
  if (!load_clip(c)) {
    WARN("real data not found: skipped");
    return;
  }
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0, 1.0);  // below the stated 2 degrees
  Eigen::MatrixXd s = c.rec.sensors;
  for (Eigen::Index k = 0; k < s.size(); ++k) s(k) += noise(rng);
  SensorFitOptions o;
  o.fraction = 1;
  o.gain = SensorFitOptions::Gain::Adaptive;
  o.self_calibration = false;
  auto fitted = wrap(c, c.rec.poses, o);
  const std::vector<FrameEstimate> est = run(*fitted, s);
  // The same estimate with a fixed gain follows the noise.
  o.gain = SensorFitOptions::Gain::Fixed;
  auto fixed = wrap(c, c.rec.poses, o);
  const std::vector<FrameEstimate> follows = run(*fixed, s);
  double adaptive_moves = 0, fixed_moves = 0;
  int frames_moved = 0;
  for (std::size_t t = 0; t < est.size(); ++t) {
    const double m = (est[t].pose - c.rec.poses.row(t).transpose()).norm();
    adaptive_moves += m;
    frames_moved += m > 0;
    fixed_moves += (follows[t].pose - c.rec.poses.row(t).transpose()).norm();
  }
  INFO("frames moved " << frames_moved << " of " << est.size() << "; total moves " << adaptive_moves << " vs "
                       << fixed_moves);
  CHECK(frames_moved <= 5);  // a rare noise draw beyond 2 sigma in the first frames
  CHECK(adaptive_moves < 0.01 * fixed_moves);
}

TEST_CASE("sensor_fit: off by default, and a model file brings the wrapper back with its config", "[sensor_fit]") {
  Clip a, b;
  if (!load_clip(a) || !load_clip(b, "walk_normal_001")) {
    WARN("real data not found: skipped");
    return;
  }
  baselines::register_baseline_methods();
  PluginRegistry::Options ro;
  ro.use_environment = false;
  ro.use_install_prefix = false;
  const PluginRegistry registry(ro);
  // Both clips share one body model so the set is consistent.
  const auto recs = data::make_recordings(
      {data::load_motion_file(test_data::real_data_root() + "/bandai-namco/dataset-2/data/dataset-2_wave-left-hand_normal_001.bvh"),
       data::load_motion_file(test_data::real_data_root() + "/bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh")},
      data::FoldOptions{});
  TrainingSet set;
  set.activities = {"wave-left-hand", "walk"};
  set.recordings = recs;
  set.activity_of = {0, 1};
  SensorSetup sensors;
  sensors.sensors = a.specs;
  sensors.columns = data::SensorModel(*recs[0].body, a.specs).columns(data::Observation::PitchRoll);
  set.sensor_columns = sensors.columns;
  const std::string text = "[model]\nmethod = nearest_neighbour\n[sensor_fit]\nfraction = 0.3\n";
  const Config config = Config::from_string(text, "fit.ini");
  const TrainContext ctx{config, registry, nullptr, false};
  TrainedMethod t = train_method("nearest_neighbour", set, sensors, ctx, text);
  REQUIRE(dynamic_cast<SensorFitEstimator*>(t.estimator.get()) != nullptr);
  CHECK(t.estimator->method() == "nearest_neighbour");
  const ModelFile back = parse_model(serialize_model(t.file), "fit.mtm");
  std::unique_ptr<Estimator> loaded = load_estimator(back, registry);
  REQUIRE(dynamic_cast<SensorFitEstimator*>(loaded.get()) != nullptr);
  CHECK(dynamic_cast<SensorFitEstimator&>(*loaded).options().fraction == 0.3);
  const Eigen::MatrixXd s = recs[0].sensors.topRows(60).array() + 2.5;
  const auto x = run(*t.estimator, s), y = run(*loaded, s);
  for (std::size_t k = 0; k < x.size(); ++k) CHECK(x[k].pose == y[k].pose);

  // Without [sensor_fit] (and in model files written before it), the method alone.
  const std::string plain = "[model]\nmethod = nearest_neighbour\n";
  const Config pc = Config::from_string(plain, "plain.ini");
  TrainedMethod p = train_method("nearest_neighbour", set, sensors, TrainContext{pc, registry, nullptr, false}, plain);
  CHECK(dynamic_cast<SensorFitEstimator*>(p.estimator.get()) == nullptr);
  CHECK(dynamic_cast<SensorFitEstimator*>(load_estimator(p.file, registry).get()) == nullptr);

  // A fraction out of range is refused with the key.
  const Config bad = Config::from_string("[sensor_fit]\nfraction = 1.5\n", "bad.ini");
  CHECK_THROWS_WITH(SensorFitOptions::from(bad), Catch::Contains("fraction") && Catch::Contains("bad.ini"));
  // Without a body model there is nothing to fit.
  SensorFitOptions on;
  on.fraction = 0.5;
  CHECK_THROWS_WITH(with_sensor_fit(std::make_unique<TablePoses>(recs[0].poses, 12), on, nullptr, a.specs,
                                    data::Observation::PitchRoll),
                    Catch::Contains("body model"));
}
