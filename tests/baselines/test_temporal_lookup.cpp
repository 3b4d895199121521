#include <catch2/catch.hpp>

#include <cmath>

#include "manitrack/baselines/baselines.hpp"
#include "manitrack/baselines/temporal_lookup.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack;
using baselines::TemporalLookup;
using baselines::TemporalLookupOptions;

namespace {

// Two activities whose frames look alike one at a time but move differently: activity "up" ramps
// its single sensor value 0 -> 20, activity "down" ramps it 20 -> 0 (the same values, reversed).
// The pose is (value, direction): a frame-wise lookup cannot tell the direction, a history can.
engine::TrainingSet ramps() {
  engine::TrainingSet set;
  set.activities = {"up", "down"};
  set.sensor_columns = {"s.pitch"};
  for (int a = 0; a < 2; ++a)
    for (int take = 0; take < 3; ++take) {
      data::Recording r;
      r.name = set.activities[a] + std::to_string(take);
      const int n = 41;
      r.sensors.resize(n, 1);
      r.poses.resize(n, 2);
      for (int t = 0; t < n; ++t) {
        const double v = (a == 0 ? t : n - 1 - t) * 0.5 + 0.01 * take;
        r.sensors(t, 0) = v;
        r.poses.row(t) << v, a == 0 ? 1.0 : -1.0;
      }
      set.recordings.push_back(r);
      set.activity_of.push_back(a);
    }
  return set;
}

TemporalLookupOptions options(const std::string& text) {
  return TemporalLookupOptions::from(engine::Config::from_string("[temporal_lookup]\n" + text, "test.ini"));
}

}  // namespace

TEST_CASE("temporal_lookup: a history tells apart what a frame cannot") {
  // A "down" stream: 20 -> 0.
  Eigen::MatrixXd s(30, 1);
  for (int t = 0; t < 30; ++t) s(t, 0) = 19.5 - 0.5 * t;
  auto frame_wise = TemporalLookup::train(ramps(), options("k = 1\n"));
  auto lagged = TemporalLookup::train(ramps(), options("k = 1\noffsets = 0,-2\n"));
  CHECK(frame_wise->causal());
  std::vector<engine::FrameEstimate> a, b;
  frame_wise->estimate_sequence(s, 1, a);
  lagged->estimate_sequence(s, 1, b);
  int right_a = 0, right_b = 0;
  for (int t = 2; t < 30; ++t) {  // from frame 2 on the lagged feature has its history
    right_b += b[static_cast<std::size_t>(t)].activity == 1;
    right_a += a[static_cast<std::size_t>(t)].activity == 1;
    CHECK(b[static_cast<std::size_t>(t)].pose[1] == -1.0);
  }
  CHECK(right_b == 28);
  CHECK(right_a < 28);  // the same values exist in "up": a frame alone is ambiguous
  // The first frame has no history: it is answered (finite pose, an activity) as if the person
  // had held still, never with NaN.
  CHECK(b[0].pose.allFinite());
  CHECK(b[0].activity >= 0);
}

TEST_CASE("temporal_lookup: reset() forgets the past, so stepping after a reset gives estimate_sequence's estimates") {
  Eigen::MatrixXd s(40, 1);
  for (int t = 0; t < 40; ++t) s(t, 0) = t < 20 ? 0.5 * t : 10 - 0.5 * (t - 20);
  s(7, 0) = std::nan("");  // a missing value on the way
  for (const char* text : {"offsets = 0,-4\nk = 3\n", "activity = vote\nvote_window = 5\n",
                           "activity = hmm\nhmm_neighbours = 5\nhmm_bandwidth = 1\noffsets = 0,-3\n"}) {
    INFO(text);
    auto lookup = TemporalLookup::train(ramps(), options(text));
    REQUIRE(lookup->causal());
    std::vector<engine::FrameEstimate> all;
    lookup->estimate_sequence(s, 1, all);
    lookup->reset(1);
    engine::FrameEstimate e;
    for (Eigen::Index t = 0; t < s.rows(); ++t) {
      lookup->step(s.row(t).transpose(), e);
      const auto& ref = all[static_cast<std::size_t>(t)];
      CHECK(e.activity == ref.activity);
      CHECK(e.confidence == ref.confidence);
      CHECK(((e.pose - ref.pose).array().abs() < 1e-12 || (e.pose.array().isNaN() && ref.pose.array().isNaN())).all());
    }
  }
}

TEST_CASE("temporal_lookup: offline variants use the future and refuse to stream") {
  auto centred = TemporalLookup::train(ramps(), options("offsets = -2,0,2\nactivity = hmm\nhmm_pass = forward_backward\n"));
  CHECK_FALSE(centred->causal());
  engine::FrameEstimate e;
  CHECK_THROWS_WITH(centred->step(Eigen::VectorXd::Zero(1), e), Catch::Contains("uses future frames"));
  // Offline the very first frame of an "up" stream already knows the direction from its future.
  Eigen::MatrixXd s(20, 1);
  for (int t = 0; t < 20; ++t) s(t, 0) = 0.5 * t + 1;
  std::vector<engine::FrameEstimate> all;
  centred->estimate_sequence(s, 1, all);
  for (const auto& f : all) CHECK(f.activity == 0);
  // k = 1 with the exact training feature returns its pose exactly.
  auto nn = TemporalLookup::train(ramps(), options("k = 1\n"));
  nn->estimate_sequence(s.topRows(1), 1, all);
  CHECK(all[0].pose[0] == Approx(1.0).margin(0.02));
}

TEST_CASE("temporal_lookup: options are checked with file:line, the model state round-trips") {
  CHECK_THROWS_WITH(options("k = 0\n"), Catch::Contains("test.ini:2: [temporal_lookup] k"));
  CHECK_THROWS_WITH(options("offsets = 0,x\n"), Catch::Contains("test.ini:2: [temporal_lookup] offsets"));
  CHECK_THROWS_WITH(options("hmm_stay = 1\n"), Catch::Contains("(0, 1)"));
  CHECK_THROWS_WITH(options("activity = majority\n"), Catch::Contains("majority"));
  auto lookup = TemporalLookup::train(ramps(), options("offsets = 0,-2\nactivity = hmm\nhmm_neighbours = 4\n"));
  StateArchive a;
  lookup->save(a);
  auto loaded = TemporalLookup::load(a);
  Eigen::MatrixXd s(25, 1);
  for (int t = 0; t < 25; ++t) s(t, 0) = 12 - 0.5 * t;
  std::vector<engine::FrameEstimate> x, y;
  lookup->estimate_sequence(s, 1, x);
  loaded->estimate_sequence(s, 1, y);
  for (std::size_t t = 0; t < x.size(); ++t) {
    CHECK(x[t].activity == y[t].activity);
    CHECK(x[t].pose == y[t].pose);
  }
}

// self_calibration = neighbours ([temporal_lookup], the same estimate as [tracker]
// self_calibration): a constant offset on the test stream's columns is estimated from the residual
// to the neighbours' training readings and removed. The training frames lie on a circle of radius
// 10 (pose = the point itself), so an offset moves the stream off the circle in a direction that
// turns with the phase, and a full turn identifies it.
TEST_CASE("temporal_lookup: self_calibration = neighbours estimates a constant offset and removes it") {
  engine::TrainingSet set;
  set.activities = {"loop"};
  set.sensor_columns = {"s.pitch", "s.roll"};
  for (int take = 0; take < 2; ++take) {
    data::Recording r;
    r.name = "loop" + std::to_string(take);
    const int n = 120;  // two turns, 6 degrees a frame; the takes half a frame apart
    r.sensors.resize(n, 2);
    for (int t = 0; t < n; ++t) {
      const double phase = 2 * M_PI * (t + 0.5 * take) / 60.0;
      r.sensors.row(t) << 10 * std::cos(phase), 10 * std::sin(phase);
    }
    r.poses = r.sensors;
    set.recordings.push_back(r);
    set.activity_of.push_back(0);
  }
  const int n = 400;
  Eigen::MatrixXd truth(n, 2);
  for (int t = 0; t < n; ++t) truth.row(t) << 10 * std::cos(2 * M_PI * t / 50.0), 10 * std::sin(2 * M_PI * t / 50.0);
  const Eigen::RowVector2d offset(3.0, -2.0);
  const Eigen::MatrixXd shifted = truth.rowwise() + offset;
  const auto error = [&](const std::vector<engine::FrameEstimate>& est) {  // second half
    double e = 0;
    for (int t = n / 2; t < n; ++t) e += (est[static_cast<std::size_t>(t)].pose.transpose() - truth.row(t)).norm();
    return e / (n / 2);
  };
  const std::string memory = "self_calibration_halflife = 100\nself_calibration_prior = 0\nk = 4\n";
  auto plain = TemporalLookup::train(set, options(memory));
  auto calibrated = TemporalLookup::train(set, options(memory + "self_calibration = neighbours\n"));
  std::vector<engine::FrameEstimate> raw, fixed, stepped;
  plain->estimate_sequence(shifted, 1, raw);
  calibrated->estimate_sequence(shifted, 1, fixed);
  const double raw_error = error(raw), fixed_error = error(fixed);
  INFO("pose error (second half) raw " << raw_error << ", self-calibrated " << fixed_error);
  CHECK(raw_error > 2.0);               // the offset's radial part shows in the pose
  CHECK(fixed_error < 0.5 * raw_error);
  // Stepping gives estimate_sequence's estimates (a causal variant), and the offsets it ends with
  // are the offset within 20 %.
  calibrated->reset(1);
  engine::FrameEstimate e;
  for (int t = 0; t < n; ++t) {
    calibrated->step(shifted.row(t).transpose(), e);
    CHECK(e.pose == fixed[static_cast<std::size_t>(t)].pose);
  }
  const Eigen::VectorXd b = calibrated->sensor_offsets();
  INFO("estimated offset " << b.transpose());
  for (int j = 0; j < 2; ++j) CHECK(std::abs(b[j] - offset[j]) < 0.2 * std::abs(offset[j]));
  CHECK(plain->sensor_offsets().isZero(0));
  // Offline (a centred feature) calibrates in the same forward order and gains as much.
  auto centred = TemporalLookup::train(set, options(memory + "self_calibration = neighbours\noffsets = -2,0,2\n"));
  auto centred_plain = TemporalLookup::train(set, options(memory + "offsets = -2,0,2\n"));
  std::vector<engine::FrameEstimate> offline, offline_raw;
  centred->estimate_sequence(shifted, 1, offline);
  centred_plain->estimate_sequence(shifted, 1, offline_raw);
  INFO("offline: raw " << error(offline_raw) << ", self-calibrated " << error(offline));
  CHECK(error(offline) < 0.5 * error(offline_raw));
  // The model state keeps the option.
  StateArchive a;
  calibrated->save(a);
  auto loaded = TemporalLookup::load(a);
  CHECK(loaded->options().self_calibration);
  std::vector<engine::FrameEstimate> again;
  loaded->estimate_sequence(shifted, 1, again);
  CHECK(again.back().pose == fixed.back().pose);
  // Refusals name the key and what to do.
  CHECK_THROWS_WITH(options("offsets = -2\nself_calibration = neighbours\n"), Catch::Contains("must include 0"));
  TemporalLookupOptions programmatic;  // built in code rather than read from a config
  programmatic.self_calibration = true;
  programmatic.history = data::ObservationHistory({-2});
  CHECK_THROWS_WITH(TemporalLookup::train(set, programmatic), Catch::Contains("must include 0"));
  CHECK_THROWS_WITH(options("self_calibration_halflife = 0\n"),
                    Catch::Contains("test.ini:2: [temporal_lookup] self_calibration_halflife"));
  CHECK_THROWS_WITH(options("self_calibration = rotation\n"), Catch::Contains("rotation"));
}
