// The analytic sensor model h(y) and the pose fitted to a reading (data/sensor_fit.hpp), on real
// Bandai motion capture with the default six sensors.
#include <catch2/catch.hpp>

#include <cmath>

#include "helpers.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/data/sensor_fit.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack::data;

namespace {

struct Wave {
  Recording rec;
  std::vector<SensorSpec> specs;
  std::shared_ptr<SensorPoseModel> model;
};

// A clean recording (body fitted on itself) and its sensor pose model; empty without real data.
bool load_wave(Wave& w) {
  const std::string root = test_data::real_data_root();
  if (root.empty()) return false;
  const std::vector<MotionFile> files = {
      load_motion_file(root + "/bandai-namco/dataset-2/data/dataset-2_wave-left-hand_normal_001.bvh")};
  w.rec = make_recordings(files, FoldOptions{})[0];
  w.specs = skeleton_profile(w.rec.source).sensors;
  w.model = std::make_shared<SensorPoseModel>(w.rec.body, SensorModel(*w.rec.body, w.specs), Observation::PitchRoll);
  return true;
}

double angle_gap(double a, double b) { return std::abs(std::remainder(a - b, 360.0)); }

}  // namespace

TEST_CASE("h(y) of the encoded motion reproduces the clean sensors the synthesis reads", "[data][sensor_fit][real]") {
  Wave w;
  if (!load_wave(w)) {
    WARN("real data not found: skipped");
    return;
  }
  REQUIRE(w.model->sensor_dim() == w.rec.sensors.cols());
  double worst = 0;
  for (Eigen::Index f = 0; f < w.rec.poses.rows(); f += 7) {
    const Eigen::VectorXd h = w.model->observe(w.rec.poses.row(f).transpose());
    for (Eigen::Index j = 0; j < h.size(); ++j) worst = std::max(worst, angle_gap(h(j), w.rec.sensors(f, j)));
  }
  // Exact up to the pose encoding's rounding (and roll near the gimbal lock, absent here).
  CHECK(worst < 1e-6);
}

TEST_CASE("fit: fraction 1 makes every sensor read the observation, 0 changes nothing, unsensed joints stay",
          "[data][sensor_fit][real]") {
  Wave w;
  if (!load_wave(w)) {
    WARN("real data not found: skipped");
    return;
  }
  const BodyModel& body = *w.rec.body;
  // The estimate: the pose 20 frames earlier; the observation: this frame's clean reading.
  for (Eigen::Index f = 40; f < w.rec.poses.rows(); f += 53) {
    const Eigen::VectorXd s = w.rec.sensors.row(f).transpose();
    Eigen::VectorXd y = w.rec.poses.row(f - 20).transpose();
    const Eigen::VectorXd before = y;
    w.model->fit(s, 0.0, y);
    CHECK(y == before);
    w.model->fit(s, 1.0, y);
    const Eigen::VectorXd h = w.model->observe(y);
    for (Eigen::Index j = 0; j < h.size(); ++j) {
      INFO("frame " << f << " column " << j);
      CHECK(angle_gap(h(j), s(j)) < 1e-6);
    }
    // Only the sensed segments' rotations moved.
    std::vector<bool> sensed(body.joint_count(), false);
    for (const SensorSpec& spec : w.specs)
      for (int k = 0; k < body.joint_count(); ++k)
        if (body.joint_names()[k] == spec.segment) sensed[k] = true;
    for (int k = 0; k < body.joint_count(); ++k) {
      const int n = k == 0 ? 2 : 3;
      const double moved = (y.segment(body.pose_offset(k), n) - before.segment(body.pose_offset(k), n)).norm();
      INFO("joint " << body.joint_names()[k]);
      if (!sensed[k]) CHECK(moved == 0);
    }
  }
}

TEST_CASE("fit: a fraction turns a segment that share of the way, a missing value leaves its segment",
          "[data][sensor_fit][real]") {
  Wave w;
  if (!load_wave(w)) {
    WARN("real data not found: skipped");
    return;
  }
  const Eigen::Index f = 120;
  const Eigen::VectorXd s = w.rec.sensors.row(f).transpose();
  const Eigen::VectorXd y0 = w.rec.poses.row(f - 25).transpose();
  const Eigen::VectorXd before = w.model->residual_angles(s, y0);
  Eigen::VectorXd y = y0;
  w.model->fit(s, 0.5, y);
  const Eigen::VectorXd after = w.model->residual_angles(s, y);
  // Upper arms (2, 3) and shins (4, 5): no sensed segment above them, so exactly half remains.
  // Forearms (0, 1) move with their upper arm first, so only "closer than before" holds.
  for (int i = 2; i < 6; ++i) {
    INFO("sensor " << w.specs[i].name << ": " << before(i) << " -> " << after(i));
    CHECK(after(i) == Approx(0.5 * before(i)).margin(1e-9));
  }
  for (int i = 0; i < 2; ++i) CHECK(after(i) < before(i) + 1e-12);
  CHECK(before.maxCoeff() > 0.05);  // the test moves something

  Eigen::VectorXd missing = s;
  missing(8) = std::numeric_limits<double>::quiet_NaN();  // left shin pitch
  y = y0;
  w.model->fit(missing, 1.0, y);
  const Eigen::VectorXd fitted = w.model->residual_angles(s, y);
  CHECK(std::isnan(w.model->residual_angles(missing, y)(4)));
  CHECK(fitted(4) == Approx(before(4)).margin(1e-12));  // the left shin as estimated
  CHECK(fitted(5) < 1e-9);                              // the right one fitted
}

TEST_CASE("SensorPoseModel refuses what it cannot fit, naming it", "[data][sensor_fit][real]") {
  Wave w;
  if (!load_wave(w)) {
    WARN("real data not found: skipped");
    return;
  }
  std::vector<SensorSpec> specs = w.specs;
  specs[0].segment = "Hips";  // the pelvis: its rotation is not one local rotation of the set
  specs[0].toward = "Spine";
  try {
    SensorPoseModel m(w.rec.body, SensorModel(*w.rec.body, specs), Observation::PitchRoll);
    FAIL("accepted a sensor on the pelvis");
  } catch (const manitrack::Error& e) {
    CHECK_THAT(e.what(), Catch::Contains(specs[0].name) && Catch::Contains("Hips"));
  }
  Eigen::VectorXd y = w.rec.poses.row(0).transpose();
  CHECK_THROWS_WITH(w.model->fit(w.rec.sensors.row(0).transpose(), 1.5, y), Catch::Contains("[0, 1]"));
  CHECK_THROWS_WITH(w.model->observe(Eigen::VectorXd::Zero(5)), Catch::Contains("expected d_y"));
}
