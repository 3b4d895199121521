#include <catch2/catch.hpp>

#include <random>

#include "helpers.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/data/metrics.hpp"
#include "manitrack/data/pose.hpp"
#include "manitrack/data/rotation.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack::data;
using Catch::Matchers::Contains;

namespace {

// A humanoid-ish synthetic skeleton: root -> pelvis -> spine -> arm -> forearm -> hand,
// pelvis -> leg -> shin -> foot; pelvis rest rotated 90 deg (like Bandai) so that a raw
// log map would sit near the cut.
std::shared_ptr<Skeleton> toy_skeleton() {
  auto s = std::make_shared<Skeleton>();
  s->names = {"root", "pelvis", "spine", "arm", "forearm", "hand", "leg", "shin", "foot"};
  s->parents = {-1, 0, 1, 2, 3, 4, 1, 6, 7};
  s->offsets.resize(9, 3);
  s->offsets << 0, 0, 0, 0, 900, 0, 100, 0, 0, 300, 0, 150, 250, 0, 0, 230, 0, 0, -50, 0, 90, 400, 0, 0, 420, 0, 0;
  s->end_sites.setZero(9, 3);
  return s;
}

Motion random_motion(std::shared_ptr<const Skeleton> s, int n, double spread_rad, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, spread_rad);
  Motion m;
  m.skeleton = s;
  m.fps = 30;
  m.rotations.resize(n, 4 * s->size());
  m.translations.resize(n, 3 * s->size());
  const Eigen::Quaterniond rest_pelvis(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  for (int f = 0; f < n; ++f) {
    for (int j = 0; j < s->size(); ++j) {
      Eigen::Quaterniond q = rotvec_exp(Eigen::Vector3d(nd(rng), nd(rng), nd(rng)));
      if (j == 0) q = Eigen::Quaterniond(Eigen::AngleAxisd(f * 0.3, Eigen::Vector3d::UnitY()));  // heading only
      if (j == 1) q = rest_pelvis * q;
      set_quat(m.rotations, f, j, q);
      m.translations.block<1, 3>(f, 3 * j) = s->offsets.row(j);
    }
    m.translations.block<1, 3>(f, 0) << 100.0 * f, 0, -50.0 * f;  // walking away
  }
  return m;
}

const std::vector<std::string> kSet = {"pelvis", "spine", "arm", "forearm", "hand", "leg", "shin", "foot"};

}  // namespace

TEST_CASE("Pose encoding round trip: y -> rotations -> y", "[data][pose]") {
  auto s = toy_skeleton();
  const Motion m = random_motion(s, 200, 0.4, 1);
  const BodyModel b = BodyModel::fit(s, kSet, {&m});
  CHECK(b.pose_dim() == 2 + 3 * 7);
  CHECK(b.pose_labels().size() == static_cast<std::size_t>(b.pose_dim()));
  const Eigen::MatrixXd y = b.encode(m);
  REQUIRE(y.rows() == 200);
  // y stays well inside the log map's ball (reference removes the 90 deg rest rotation).
  CHECK(y.cwiseAbs().maxCoeff() < 2.5);

  // Decode, rebuild a motion with the decoded local rotations, encode again.
  const Eigen::MatrixXd rot = b.decode_rotations(y);
  Motion m2 = m;
  for (int f = 0; f < m.frames(); ++f) {
    set_quat(m2.rotations, f, 0, Eigen::Quaterniond::Identity());  // heading dropped
    for (int k = 0; k < b.joint_count(); ++k) set_quat(m2.rotations, f, b.joints()[k], quat_at(rot, f, k));
  }
  const Eigen::MatrixXd y2 = b.encode(m2);
  CHECK((y - y2).cwiseAbs().maxCoeff() < 1e-9);

  // Random y (within the ball) -> rotations -> y.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd yr(50, b.pose_dim());
  for (int i = 0; i < yr.size(); ++i) yr.data()[i] = u(rng);
  const Eigen::MatrixXd rr = b.decode_rotations(yr);
  Motion m3 = select_frames(m, 0, 49);
  for (int f = 0; f < 50; ++f) {
    set_quat(m3.rotations, f, 0, Eigen::Quaterniond::Identity());
    for (int k = 0; k < b.joint_count(); ++k) set_quat(m3.rotations, f, b.joints()[k], quat_at(rr, f, k));
  }
  CHECK((b.encode(m3) - yr).cwiseAbs().maxCoeff() < 1e-9);
}

TEST_CASE("Pose vector and positions ignore heading and root translation", "[data][pose]") {
  auto s = toy_skeleton();
  Motion m = random_motion(s, 60, 0.3, 2);
  const BodyModel b = BodyModel::fit(s, kSet, {&m});
  const Eigen::MatrixXd y = b.encode(m);
  const Eigen::MatrixXd p = b.joint_positions(m);
  Motion turned = m;
  for (int f = 0; f < m.frames(); ++f) {
    const Eigen::Quaterniond h(Eigen::AngleAxisd(1.0 + 0.05 * f, Eigen::Vector3d::UnitY()));
    set_quat(turned.rotations, f, 0, h * quat_at(m.rotations, f, 0));
    turned.translations.block<1, 3>(f, 0) << -3000, 0, 1234;
  }
  CHECK((b.encode(turned) - y).cwiseAbs().maxCoeff() < 1e-9);
  CHECK((b.joint_positions(turned) - p).cwiseAbs().maxCoeff() < 1e-6);
  // The pelvis is at the origin; decoded positions equal the truth (translations = offsets).
  CHECK(p.leftCols(3).cwiseAbs().maxCoeff() == 0.0);
  CHECK((b.decode_positions(y) - p).cwiseAbs().maxCoeff() < 1e-6);
  // A tilt is kept: tilting the pelvis forward changes y.
  Motion tilted = m;
  for (int f = 0; f < m.frames(); ++f)
    set_quat(tilted.rotations, f, 0, Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX())) * quat_at(m.rotations, f, 0));
  CHECK((b.encode(tilted) - y).leftCols(2).cwiseAbs().maxCoeff() > 0.1);
}

TEST_CASE("e_ang and e_dist follow docs/method.md", "[data][metrics]") {
  auto s = toy_skeleton();
  const Motion m = random_motion(s, 40, 0.3, 3);
  const BodyModel b = BodyModel::fit(s, kSet, {&m});
  const Eigen::MatrixXd y = b.encode(m);
  const Eigen::MatrixXd p = b.joint_positions(m);
  CHECK(angular_error_deg(b, y, y).cwiseAbs().maxCoeff() < 1e-6);
  CHECK(position_error_mm_from_pose(b, y, p).maxCoeff() < 1e-6);
  // Rotate only the hand by 8 deg about its local x: e_ang = 8 / K; e_dist = 0 (the hand is
  // a leaf without end site, so no joint moves).
  Eigen::MatrixXd y2 = y;
  const int hand = 4;  // index in kSet
  for (int f = 0; f < y.rows(); ++f) {
    const Eigen::Vector3d v = y.block<1, 3>(f, b.pose_offset(hand)).transpose();
    const Eigen::Quaterniond q = rotvec_exp(v) * rotvec_exp(Eigen::Vector3d(8.0 * M_PI / 180, 0, 0));
    y2.block<1, 3>(f, b.pose_offset(hand)) = rotvec_log(q).transpose();
  }
  const Eigen::VectorXd ea = angular_error_deg(b, y2, y);
  CHECK(ea.minCoeff() == Approx(8.0 / b.joint_count()).epsilon(1e-6));
  CHECK(ea.maxCoeff() == Approx(8.0 / b.joint_count()).epsilon(1e-6));
  CHECK(position_error_mm_from_pose(b, y2, p).maxCoeff() < 1e-6);
  // Moving the positions of one joint by 70 mm: e_dist = 70 / (K - 1).
  Eigen::MatrixXd p2 = p;
  p2.col(3 * 2 + 1).array() += 70.0;
  CHECK(position_error_mm(b, p2, p).mean() == Approx(70.0 / (b.joint_count() - 1)));
}

TEST_CASE("BodyModel survives a StateArchive round trip bit-exactly", "[data][pose]") {
  auto s = toy_skeleton();
  const Motion m = random_motion(s, 30, 0.3, 4);
  const BodyModel b = BodyModel::fit(s, kSet, {&m});
  manitrack::StateArchive ar;
  b.save(ar, "body.");
  const BodyModel c = BodyModel::load(ar, "body.");
  const Eigen::MatrixXd y = b.encode(m);
  CHECK(c.joint_names() == b.joint_names());
  CHECK((c.decode_positions(y).array() == b.decode_positions(y).array()).all());
  CHECK((c.encode(m).array() == y.array()).all());
  ar.put("body.format", static_cast<std::int64_t>(99));
  CHECK_THROWS_WITH(BodyModel::load(ar, "body."), Contains("format 99"));
}

TEST_CASE("BodyModel rejects bad joint sets", "[data][pose]") {
  auto s = toy_skeleton();
  const Motion m = random_motion(s, 5, 0.3, 5);
  CHECK_THROWS_WITH(BodyModel::fit(s, {"pelvis", "wing"}, {&m}), Contains("no joint 'wing'"));
  CHECK_THROWS_WITH(BodyModel::fit(s, {"spine", "leg"}, {&m}), Contains("not below the pelvis"));
  CHECK_THROWS_WITH(BodyModel::fit(s, {"pelvis", "arm", "arm"}, {&m}), Contains("twice"));
}

TEST_CASE("Bandai default body: 21 joints, d_y 62, decode(encode) = truth", "[data][pose][real]") {
  const std::string root = test_data::real_data_root();
  if (root.empty()) {
    WARN("real data not found: skipped");
    return;
  }
  std::vector<MotionFile> files = {
      load_motion_file(root + "/bandai-namco/dataset-2/data/dataset-2_raise-up-both-hands_normal_001.bvh"),
      load_motion_file(root + "/bandai-namco/dataset-2/data/dataset-2_walk_elderly_002.bvh")};
  const std::vector<Recording> recs = make_recordings(files, FoldOptions{});
  const BodyModel& b = *recs[0].body;
  CHECK(b.joint_count() == 21);
  CHECK(b.pose_dim() == 62);
  for (const Recording& r : recs) {
    CHECK(r.poses.cols() == 62);
    CHECK(r.joint_positions.cols() == 63);
    CHECK(position_error_mm_from_pose(b, r.poses, r.joint_positions).maxCoeff() < 1e-3);
    CHECK(r.poses.cwiseAbs().maxCoeff() < M_PI - 0.3);  // far from the log map's cut
  }
}
