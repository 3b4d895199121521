#include <catch2/catch.hpp>

#include "helpers.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/data/rotation.hpp"
#include "manitrack/data/sensor_csv.hpp"
#include "manitrack/data/sensors.hpp"

using namespace manitrack::data;

namespace {

constexpr double kDeg = M_PI / 180.0;

// Orientation built from yaw/pitch/roll in the documented z-up world (z-y'-x''), then
// expressed in the BVH y-up world.
Eigen::Quaterniond from_ypr_zup(double yaw, double pitch, double roll) {
  const Eigen::Quaterniond q_zup = Eigen::AngleAxisd(yaw * kDeg, Eigen::Vector3d::UnitZ()) *
                                   Eigen::AngleAxisd(pitch * kDeg, Eigen::Vector3d::UnitY()) *
                                   Eigen::AngleAxisd(roll * kDeg, Eigen::Vector3d::UnitX());
  return yup_to_zup().conjugate() * q_zup;
}

// One-segment body for sensor tests: root -> upper (bone down along -Y) -> lower.
struct Limb {
  std::shared_ptr<Skeleton> s = std::make_shared<Skeleton>();
  Motion m;
  std::shared_ptr<BodyModel> body;
  Limb(int frames) {
    s->names = {"pelvis", "lhip", "rhip", "upper", "lower"};
    s->parents = {-1, 0, 0, 0, 3};
    s->offsets.resize(5, 3);
    // hips on +x (left) and -x (right): forward = left x up = (1,0,0) x (0,1,0) = +z.
    s->offsets << 0, 0, 0, 100, 0, 0, -100, 0, 0, 0, 0, 0, 0, -300, 0;
    s->end_sites.setZero(5, 3);
    m.skeleton = s;
    m.fps = 100;
    m.rotations.resize(frames, 20);
    m.translations.resize(frames, 15);
    for (int f = 0; f < frames; ++f) {
      for (int j = 0; j < 5; ++j) {
        set_quat(m.rotations, f, j, Eigen::Quaterniond::Identity());
        m.translations.block<1, 3>(f, 3 * j) = s->offsets.row(j);
      }
    }
    body = std::make_shared<BodyModel>(BodyModel::fit(s, {"pelvis", "lhip", "rhip", "upper", "lower"}, {&m}));
  }
};

}  // namespace

TEST_CASE("Pitch/roll equal the z-y'-x'' angles of the sensor orientation, any yaw", "[data][sensors]") {
  for (double yaw : {0.0, 37.0, -120.0, 179.0}) {
    for (double pitch : {-80.0, -30.0, 0.0, 12.5, 60.0, 89.0}) {
      for (double roll : {-170.0, -90.0, -10.0, 0.0, 45.0, 135.0, 179.0}) {
        const Eigen::Vector2d pr = pitch_roll_from_orientation(from_ypr_zup(yaw, pitch, roll));
        INFO("yaw " << yaw << " pitch " << pitch << " roll " << roll);
        CHECK(pr[0] == Approx(pitch).margin(1e-7));
        CHECK(pr[1] == Approx(roll).margin(pitch == 89.0 ? 1e-5 : 1e-7));
      }
    }
  }
}

TEST_CASE("Gimbal lock: pitch +-90 is reported, roll is not recoverable, gravity stays continuous", "[data][sensors]") {
  // Two orientations at pitch 90 with different roll are the same up direction.
  const Eigen::Vector2d a = pitch_roll_from_orientation(from_ypr_zup(0, 90, 0));
  const Eigen::Vector2d b = pitch_roll_from_orientation(from_ypr_zup(0, 90, 60));
  CHECK(a[0] == Approx(90).margin(1e-6));
  CHECK(b[0] == Approx(90).margin(1e-6));
  CHECK(std::isfinite(a[1]));
  // Pitching 2 deg through the lock: pitch folds back (89 -> 89), roll jumps by 180,
  // while the gravity direction moves by 2 deg only.
  const Eigen::Vector2d before = pitch_roll_from_orientation(from_ypr_zup(0, 89, 20));
  const Eigen::Vector2d after = pitch_roll_from_orientation(from_ypr_zup(0, 91, 20));
  CHECK(after[0] == Approx(89).margin(1e-6));
  CHECK(std::abs(std::abs(after[1] - before[1]) - 180.0) < 1.0);
  const Eigen::Vector3d gb = gravity_from_pitch_roll(before[0], before[1]);
  const Eigen::Vector3d ga = gravity_from_pitch_roll(after[0], after[1]);
  CHECK((ga - gb).norm() < 3 * kDeg);
}

TEST_CASE("Gravity observation equals the pitch/roll one mapped analytically", "[data][sensors]") {
  for (double pitch : {-70.0, -5.0, 0.0, 33.0, 85.0}) {
    for (double roll : {-175.0, -60.0, 0.0, 90.0, 150.0}) {
      const Eigen::Quaterniond q = from_ypr_zup(25.0, pitch, roll);
      const Eigen::Vector3d g_direct = q.conjugate() * Eigen::Vector3d(0, -1, 0);  // y-up world
      const Eigen::Vector3d g_mapped = gravity_from_pitch_roll(pitch, roll);
      CHECK((g_direct - g_mapped).norm() < 1e-12);
      const Eigen::Vector2d back = pitch_roll_from_gravity(g_mapped);
      CHECK(back[0] == Approx(pitch).margin(1e-9));
      CHECK(back[1] == Approx(roll).margin(1e-9));
    }
  }
  // Through the sensor model: both kinds on the same motion.
  Limb limb(50);
  for (int f = 0; f < 50; ++f)
    set_quat(limb.m.rotations, f, 3, rotvec_exp(Eigen::Vector3d(0.03 * f, 0.5, -0.02 * f)));
  const SensorModel sm(*limb.body, {{"arm", "upper", "lower", "left"}}, "lhip", "rhip");
  const GlobalPose g = forward_kinematics(limb.m);
  const Eigen::MatrixXd pr = sm.observe(g, 100, Observation::PitchRoll, {}, "r");
  const Eigen::MatrixXd gr = sm.observe(g, 100, Observation::Gravity, {}, "r");
  CHECK((convert_observation(pr, Observation::PitchRoll, Observation::Gravity) - gr).cwiseAbs().maxCoeff() < 1e-12);
  CHECK((convert_observation(gr, Observation::Gravity, Observation::PitchRoll) - pr).cwiseAbs().maxCoeff() < 1e-9);
}

TEST_CASE("Mounting: hanging reads (0, 90), sideways horizontal (0, 0), straight up (0, -90)", "[data][sensors]") {
  for (const char* side : {"left", "right"}) {
    Limb limb(4);
    const bool left = std::string(side) == "left";
    // Frame 1: raised sideways to horizontal, towards the sensor's side (left = +x here).
    set_quat(limb.m.rotations, 1, 3, Eigen::Quaterniond(Eigen::AngleAxisd(left ? M_PI / 2 : -M_PI / 2, Eigen::Vector3d::UnitZ())));
    // Frame 2: raised straight up.
    set_quat(limb.m.rotations, 2, 3, Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ())));
    // Frame 3: swung forward to horizontal: the sensor x axis is vertical, the gimbal lock.
    set_quat(limb.m.rotations, 3, 3, Eigen::Quaterniond(Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX())));
    const SensorModel sm(*limb.body, {{"s", "upper", "lower", side}}, "lhip", "rhip");
    const Eigen::MatrixXd pr = sm.observe(forward_kinematics(limb.m), 100, Observation::PitchRoll, {}, "k");
    INFO(side);
    CHECK(pr(0, 0) == Approx(0).margin(1e-9));
    CHECK(pr(0, 1) == Approx(90).margin(1e-9));
    CHECK(pr(1, 0) == Approx(0).margin(1e-9));
    CHECK(pr(1, 1) == Approx(0).margin(1e-9));
    CHECK(pr(2, 0) == Approx(0).margin(1e-9));
    CHECK(pr(2, 1) == Approx(-90).margin(1e-9));
    CHECK(std::abs(pr(3, 0)) == Approx(90).margin(1e-6));
  }
}

TEST_CASE("Sensor noise is seeded and has the documented size", "[data][sensors]") {
  Limb limb(4000);
  const SensorModel sm(*limb.body, {{"a", "upper", "lower", "right"}, {"b", "upper", "lower", "left"}}, "lhip", "rhip");
  const GlobalPose g = forward_kinematics(limb.m);
  NoiseOptions n;
  n.enabled = true;
  n.seed = 42;
  const Eigen::MatrixXd a = sm.observe(g, 100, Observation::PitchRoll, n, "rec-1");
  const Eigen::MatrixXd b = sm.observe(g, 100, Observation::PitchRoll, n, "rec-1");
  CHECK((a.array() == b.array()).all());
  const Eigen::MatrixXd other_rec = sm.observe(g, 100, Observation::PitchRoll, n, "rec-2");
  CHECK((a - other_rec).cwiseAbs().maxCoeff() > 0.1);
  n.seed = 43;
  CHECK((a - sm.observe(g, 100, Observation::PitchRoll, n, "rec-1")).cwiseAbs().maxCoeff() > 0.1);
  // Per-frame sd 2 deg on each angle (the mounting offset is a constant per recording).
  const Eigen::MatrixXd clean = sm.observe(g, 100, Observation::PitchRoll, {}, "rec-1");
  for (int c = 0; c < 4; ++c) {
    const Eigen::ArrayXd d = (a.col(c) - clean.col(c)).array();
    const double sd = std::sqrt((d - d.mean()).square().mean());
    CHECK(sd == Approx(2.0).epsilon(0.06));
  }
  // Mounting offset only: constant over the recording, a few degrees.
  n.angle_sd_deg = 0.0;
  const Eigen::MatrixXd off = sm.observe(g, 100, Observation::PitchRoll, n, "rec-1");
  CHECK((off.row(0) - off.row(3999)).cwiseAbs().maxCoeff() < 1e-9);
  CHECK((off.row(0) - clean.row(0)).cwiseAbs().maxCoeff() > 0.05);
  CHECK((off.row(0) - clean.row(0)).cwiseAbs().maxCoeff() < 25.0);
  // Drift: the offset wanders (random walk), so late frames differ from early ones.
  n.drift_sd_deg_per_sqrt_s = 2.0;
  const Eigen::MatrixXd dr = sm.observe(g, 100, Observation::PitchRoll, n, "rec-1");
  CHECK((dr.row(0) - dr.row(3999)).cwiseAbs().maxCoeff() > 0.5);
}

TEST_CASE("Default sensors on Bandai: standing reads near pitch 0 / roll 90", "[data][sensors][real]") {
  const std::string root = test_data::real_data_root();
  if (root.empty()) {
    WARN("real data not found: skipped");
    return;
  }
  const std::vector<MotionFile> files = {
      load_motion_file(root + "/bandai-namco/dataset-2/data/dataset-2_raise-up-both-hands_normal_001.bvh")};
  const std::vector<Recording> recs = make_recordings(files, FoldOptions{});
  const Eigen::MatrixXd& s = recs[0].sensors;
  REQUIRE(s.cols() == 12);
  // Frame 0 stands with arms hanging: every sensor within 35 deg of (0, 90), i.e. far
  // from the gimbal lock (pitch +-90).
  for (int i = 0; i < 6; ++i) {
    INFO("sensor " << i);
    CHECK(std::abs(s(0, 2 * i)) < 35.0);
    CHECK(std::abs(s(0, 2 * i + 1) - 90.0) < 35.0);
  }
}

namespace {
// A limb that moves: the upper segment swings through many orientations (so every axis of a
// mounting offset shows in the gravity direction), as a recorded motion does.
void swing(Limb& limb) {
  const Eigen::Index N = limb.m.rotations.rows();
  for (Eigen::Index f = 0; f < N; ++f) {
    const double t = static_cast<double>(f) / static_cast<double>(N);
    const Eigen::Quaterniond q = Eigen::AngleAxisd(1.2 * std::sin(6.0 * t), Eigen::Vector3d::UnitX()) *
                                 Eigen::AngleAxisd(0.9 * std::sin(11.0 * t + 1.0), Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(2.0 * std::sin(3.0 * t), Eigen::Vector3d::UnitY());
    set_quat(limb.m.rotations, f, 3, q);
  }
}

// Readings of the sensors mounted with the given offsets (S x 3 rotation vectors), no noise.
Eigen::MatrixXd read_with_offsets(const SensorModel& sm, const GlobalPose& g, const Eigen::MatrixXd& offsets) {
  const Eigen::MatrixXd q = sm.orientations(g, &offsets);
  Eigen::MatrixXd out(q.rows(), 2 * sm.size());
  for (Eigen::Index f = 0; f < q.rows(); ++f)
    for (int i = 0; i < sm.size(); ++i) out.block<1, 2>(f, 2 * i) = pitch_roll_from_orientation(quat_at(q, f, i)).transpose();
  return out;
}

double max_angle_difference(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  double m = 0;
  for (Eigen::Index k = 0; k < a.size(); ++k) {
    double d = std::fmod(std::abs(a(k) - b(k)), 360.0);
    m = std::max(m, std::min(d, 360.0 - d));
  }
  return m;
}
}  // namespace

TEST_CASE("Mounting calibration recovers known offsets and removes them", "[data][sensors]") {
  Limb limb(600);
  swing(limb);
  const SensorModel sm(*limb.body, {{"a", "upper", "lower", "right"}, {"b", "upper", "lower", "left"}}, "lhip", "rhip");
  const GlobalPose g = forward_kinematics(limb.m);
  Eigen::MatrixXd truth(2, 3);
  truth << 4, -6, 3, -5, 2, 7;
  truth *= kDeg;
  const Eigen::MatrixXd clean = read_with_offsets(sm, g, Eigen::MatrixXd::Zero(2, 3));
  const Eigen::MatrixXd mounted = read_with_offsets(sm, g, truth);
  REQUIRE(max_angle_difference(mounted, clean) > 3.0);  // the offsets matter

  SECTION("pitch/roll") {
    const Eigen::MatrixXd est = sm.estimate_mounting_offsets(g, mounted, Observation::PitchRoll);
    CHECK((est - truth).cwiseAbs().maxCoeff() < 1e-6);
    CHECK(max_angle_difference(sm.remove_mounting_offsets(mounted, Observation::PitchRoll, est), clean) < 1e-4);
  }
  SECTION("gravity") {
    const Eigen::MatrixXd grav = convert_observation(mounted, Observation::PitchRoll, Observation::Gravity);
    const Eigen::MatrixXd est = sm.estimate_mounting_offsets(g, grav, Observation::Gravity);
    CHECK((est - truth).cwiseAbs().maxCoeff() < 1e-6);
    const Eigen::MatrixXd fixed = sm.remove_mounting_offsets(grav, Observation::Gravity, est);
    CHECK((fixed - convert_observation(clean, Observation::PitchRoll, Observation::Gravity)).cwiseAbs().maxCoeff() < 1e-6);
  }
  SECTION("missing values are left out and stay missing") {
    Eigen::MatrixXd holes = mounted;
    for (Eigen::Index f = 0; f < holes.rows(); f += 3) holes(f, 1) = std::numeric_limits<double>::quiet_NaN();
    const Eigen::MatrixXd est = sm.estimate_mounting_offsets(g, holes, Observation::PitchRoll);
    CHECK((est - truth).cwiseAbs().maxCoeff() < 1e-6);
    const Eigen::MatrixXd fixed = sm.remove_mounting_offsets(holes, Observation::PitchRoll, est);
    // A reading with one angle missing has no gravity direction to rotate: left as read.
    CHECK(fixed(0, 0) == holes(0, 0));
    CHECK(std::isnan(fixed(0, 1)));
    CHECK(std::isfinite(fixed(1, 0)));
  }
  SECTION("a sensor without enough readings gets no offset") {
    Eigen::MatrixXd holes = mounted;
    holes.leftCols(2).setConstant(std::numeric_limits<double>::quiet_NaN());
    const Eigen::MatrixXd est = sm.estimate_mounting_offsets(g, holes, Observation::PitchRoll);
    CHECK(est.row(0).isZero());
    CHECK((est.row(1) - truth.row(1)).cwiseAbs().maxCoeff() < 1e-6);
  }
  SECTION("wrong sizes are refused") {
    CHECK_THROWS_WITH(sm.estimate_mounting_offsets(g, mounted.topRows(10), Observation::PitchRoll),
                      Catch::Contains("expected 600 x 4"));
    CHECK_THROWS_WITH(sm.remove_mounting_offsets(mounted, Observation::PitchRoll, truth.topRows(1)),
                      Catch::Contains("expected 2 x 3"));
  }
}

TEST_CASE("Mounting calibration of noisy readings leaves the per-frame noise only", "[data][sensors]") {
  Limb limb(3000);
  swing(limb);
  const SensorModel sm(*limb.body, {{"a", "upper", "lower", "right"}, {"b", "upper", "lower", "left"}}, "lhip", "rhip");
  const GlobalPose g = forward_kinematics(limb.m);
  NoiseOptions n;
  n.enabled = true;
  n.seed = 5;
  const Eigen::MatrixXd clean = sm.observe(g, 100, Observation::PitchRoll, {}, "rec");
  const Eigen::MatrixXd noisy = sm.observe(g, 100, Observation::PitchRoll, n, "rec");
  const Eigen::MatrixXd fixed = sm.remove_mounting_offsets(
      noisy, Observation::PitchRoll, sm.estimate_mounting_offsets(g, noisy, Observation::PitchRoll));
  // The mounting offset shows as a per-column bias of about a degree or more; after the
  // calibration what is left is the 2 deg per-frame noise around the clean reading.
  double raw_bias = 0, fixed_bias = 0;
  for (int c = 0; c < 4; ++c) {
    raw_bias = std::max(raw_bias, std::abs((noisy.col(c) - clean.col(c)).mean()));
    fixed_bias = std::max(fixed_bias, std::abs((fixed.col(c) - clean.col(c)).mean()));
    const Eigen::ArrayXd d = (fixed.col(c) - clean.col(c)).array();
    CHECK(std::sqrt(d.square().mean()) < 2.3);
  }
  CHECK(raw_bias > 1.0);
  CHECK(fixed_bias < 0.2);
}
