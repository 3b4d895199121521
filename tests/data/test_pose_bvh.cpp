// BVH out: the writer (format_bvh), Euler extraction, and poses written on the training
// skeleton (pose_bvh) read back through the project's own reader.
#include <catch2/catch.hpp>

#include <random>

#include "helpers.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/data/pose_bvh.hpp"
#include "manitrack/data/rotation.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack::data;
using Catch::Matchers::Contains;

namespace {

double quat_distance(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) { return a.angularDistance(b); }

// root (6 channels) -> pelvis -> {spine -> arm -> forearm -> hand, leg -> shin -> foot}, cm.
std::shared_ptr<Skeleton> toy_skeleton() {
  auto s = std::make_shared<Skeleton>();
  s->names = {"root", "pelvis", "spine", "arm", "forearm", "hand", "leg", "shin", "foot"};
  s->parents = {-1, 0, 1, 2, 3, 4, 1, 6, 7};
  s->offsets.resize(9, 3);
  s->offsets << 0, 0, 0, 0, 900, 0, 100, 0, 0, 300, 0, 150, 250, 0, 0, 230, 0, 0, -50, 0, 90, 400, 0, 0, 420, 0, 0;
  s->end_sites.setZero(9, 3);
  s->end_sites.row(8) << 120, 0, 0;
  s->mm_per_unit = 10;
  const std::vector<Channel> six = {Channel::Xposition, Channel::Yposition, Channel::Zposition,
                                    Channel::Zrotation, Channel::Xrotation, Channel::Yrotation};
  const std::vector<Channel> three = {Channel::Yrotation, Channel::Xrotation, Channel::Zrotation};
  s->channels = {six, six, three, three, three, three, three, three, three};
  return s;
}

Motion random_motion(std::shared_ptr<const Skeleton> s, int n, double spread_rad, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, spread_rad);
  Motion m;
  m.skeleton = s;
  m.rotations.resize(n, 4 * s->size());
  m.translations.resize(n, 3 * s->size());
  // The pelvis lies on its side (rest 90 deg about x): the leg hangs along -y.
  const Eigen::Quaterniond rest_leg(Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitZ()));
  for (int f = 0; f < n; ++f) {
    for (int j = 0; j < s->size(); ++j) {
      Eigen::Quaterniond q = rotvec_exp(Eigen::Vector3d(nd(rng), nd(rng), nd(rng)));
      if (j == 0) q = Eigen::Quaterniond(Eigen::AngleAxisd(f * 0.3, Eigen::Vector3d::UnitY()));  // heading only
      if (j == 6) q = rest_leg * q;
      set_quat(m.rotations, f, j, q);
      m.translations.block<1, 3>(f, 3 * j) = s->offsets.row(j);
    }
    m.translations.block<1, 3>(f, 0) << 100.0 * f, 0, -50.0 * f;
  }
  return m;
}

}  // namespace

TEST_CASE("Euler angles from a quaternion invert euler_intrinsic_deg in all six orders", "[data][rotation]") {
  const int orders[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-180.0, 180.0);
  for (const auto& axes : orders) {
    for (int trial = 0; trial < 300; ++trial) {
      double in[3] = {u(rng), u(rng) / 2, u(rng)};
      if (trial % 50 == 0) in[1] = 90.0;    // gimbal lock
      if (trial % 50 == 1) in[1] = -90.0;
      if (trial % 50 == 2) in[1] = 89.99999;
      const Eigen::Quaterniond q = euler_intrinsic_deg(axes, in);
      double out[3];
      euler_intrinsic_from_quat(q, axes, out);
      CHECK(quat_distance(euler_intrinsic_deg(axes, out), q) < 1e-7);
      CHECK(out[1] >= -90.0);
      CHECK(out[1] <= 90.0);
      CHECK(std::abs(out[0]) <= 180.0);
      CHECK(std::abs(out[2]) <= 180.0);
      if (trial % 50 > 2) {  // away from the lock the angles themselves come back
        CHECK(out[0] == Approx(in[0]).margin(1e-8));
        CHECK(out[1] == Approx(in[1]).margin(1e-8));
        CHECK(out[2] == Approx(in[2]).margin(1e-8));
      }
    }
  }
}

TEST_CASE("format_bvh writes what parse_bvh reads, with a header comment", "[data][bvh]") {
  const BvhFile a = parse_bvh(test_data::chain_bvh("\n"), "chain.bvh");
  const std::string text = format_bvh(a, {"first line", "", "second: pitch/roll"});
  CHECK(text.rfind("HIERARCHY\n# first line\n#\n# second: pitch/roll\nROOT root\n", 0) == 0);
  const BvhFile b = parse_bvh(text, "written.bvh");
  REQUIRE(b.joints.size() == a.joints.size());
  for (std::size_t j = 0; j < a.joints.size(); ++j) {
    CHECK(b.joints[j].name == a.joints[j].name);
    CHECK(b.joints[j].parent == a.joints[j].parent);
    CHECK(b.joints[j].channels == a.joints[j].channels);
    CHECK(b.joints[j].offset == a.joints[j].offset);
    CHECK(b.joints[j].has_end_site == a.joints[j].has_end_site);
    CHECK(b.joints[j].end_site == a.joints[j].end_site);
  }
  CHECK(b.frame_time == Approx(a.frame_time).epsilon(1e-9));
  CHECK(b.frames == a.frames);
  // A '#' line anywhere but before ROOT is still an error (the dialect stays strict).
  std::string bad = text;
  bad.insert(bad.find("MOTION"), "# late comment\n");
  CHECK_THROWS_WITH(parse_bvh(bad, "late.bvh"), Contains("late.bvh:") && Contains("expected MOTION"));
  BvhFile broken = a;
  broken.frames.conservativeResize(Eigen::NoChange, a.frames.cols() - 1);
  CHECK_THROWS_WITH(format_bvh(broken), Contains("joint 'b'") && Contains("past the last column"));
}

TEST_CASE("Poses written as BVH read back to the same pose vector (decode -> write -> read -> encode)",
          "[data][pose][bvh]") {
  auto s = toy_skeleton();
  const Motion m = random_motion(s, 120, 0.5, 3);
  // "hand" is outside the tracked set: it must come back at its reference rotation.
  const BodyModel body = BodyModel::fit(s, {"pelvis", "spine", "arm", "forearm", "leg", "shin", "foot"}, {&m});
  const Eigen::MatrixXd y = body.encode(m);
  const std::string text = format_pose_bvh(body, body.decode_rotations(y), 25.0, "toy test");
  CHECK_THAT(text, Contains("# manitrack: toy test") && Contains("heading"));
  const BvhFile bvh = parse_bvh(text, "toy.bvh");
  CHECK(bvh.fps() == Approx(25.0).epsilon(1e-8));
  CHECK(bvh.frames.rows() == 120);
  for (int j = 0; j < s->size(); ++j) CHECK(bvh.joints[static_cast<std::size_t>(j)].channels == s->channels[static_cast<std::size_t>(j)]);
  const Motion back = motion_from_bvh(bvh, s->mm_per_unit);
  const Eigen::MatrixXd y_back = body.encode(back);
  CHECK((y_back - y).cwiseAbs().maxCoeff() < 1e-6);
  // Positions (heading removed, pelvis at the origin) agree with the decoded ones.
  CHECK((body.joint_positions(back) - body.decode_positions(y)).cwiseAbs().maxCoeff() < 1e-3);
  const Eigen::Quaterniond hand_ref = quat_at(body.reference_rotations(), 0, 5);
  const GlobalPose fk = forward_kinematics(back);
  const double h = standing_height_mm(body);
  CHECK(h > 800);  // pelvis above the toy's foot end site
  for (Eigen::Index f = 0; f < back.frames(); ++f) {
    CHECK(quat_distance(quat_at(back.rotations, f, 5), hand_ref) < 1e-7);
    CHECK(quat_distance(quat_at(back.rotations, f, 0), Eigen::Quaterniond::Identity()) < 1e-9);  // no heading
    // The pelvis at (0, h, 0) in every frame: root translation is not observable.
    CHECK(fk.positions(f, 3) == Approx(0.0).margin(1e-6));
    CHECK(fk.positions(f, 4) == Approx(h).epsilon(1e-8));
    CHECK(fk.positions(f, 5) == Approx(0.0).margin(1e-6));
  }
  // The reference pose stands on the floor: its lowest point is at y = 0.
  const Eigen::MatrixXd y_ref = Eigen::MatrixXd::Zero(1, body.pose_dim());
  const Motion ref = motion_from_bvh(parse_bvh(format_pose_bvh(body, body.decode_rotations(y_ref), 30, "ref"), "r"), 10);
  const GlobalPose rf = forward_kinematics(ref);
  double lowest = 1e9;
  for (int j = 1; j < s->size(); ++j) {
    lowest = std::min(lowest, rf.positions(0, 3 * j + 1));
    if (s->end_sites.row(j).squaredNorm() > 0)
      lowest = std::min(lowest, rf.positions(0, 3 * j + 1) +
                                    (quat_at(rf.rotations, 0, j) * Eigen::Vector3d(s->end_sites.row(j).transpose())).y());
  }
  CHECK(lowest == Approx(0.0).margin(1e-6));
}

TEST_CASE("A skeleton without stored channels gets the default layout, bad input is refused", "[data][pose][bvh]") {
  auto s = toy_skeleton();
  const Motion m = random_motion(s, 20, 0.3, 5);
  s->channels.clear();
  const BodyModel body = BodyModel::fit(s, {"pelvis", "spine", "arm", "forearm", "hand", "leg", "shin", "foot"}, {&m});
  const Eigen::MatrixXd y = body.encode(m);
  const BvhFile bvh = parse_bvh(format_pose_bvh(body, body.decode_rotations(y), 30, "default"), "d.bvh");
  CHECK(bvh.joints[0].channels.size() == 6);
  CHECK(bvh.joints[3].channels ==
        std::vector<Channel>{Channel::Zrotation, Channel::Xrotation, Channel::Yrotation});
  CHECK((body.encode(motion_from_bvh(bvh, 10)) - y).cwiseAbs().maxCoeff() < 1e-6);

  Eigen::MatrixXd q = body.decode_rotations(y);
  CHECK_THROWS_WITH(pose_bvh(body, q.leftCols(8), 30), Contains("found 8"));
  CHECK_THROWS_WITH(pose_bvh(body, q, 0), Contains("frame rate"));
  q(4, 8) = std::nan("");
  CHECK_THROWS_WITH(pose_bvh(body, q, 30), Contains("frame 4") && Contains("'arm'"));
}

TEST_CASE("The stored channel layout survives the body model's archive", "[data][pose][bvh]") {
  auto s = toy_skeleton();
  const Motion m = random_motion(s, 20, 0.3, 9);
  const BodyModel body = BodyModel::fit(s, {"pelvis", "spine", "arm"}, {&m});
  manitrack::StateArchive ar;
  body.save(ar);
  const BodyModel back = BodyModel::load(ar);
  CHECK(back.skeleton().channels == s->channels);
  ar.put("body.skeleton.channels", std::string("Xposition\nbogus"));
  CHECK_THROWS_WITH(BodyModel::load(ar), Contains("skeleton.channels"));
}

TEST_CASE("Bandai: estimate-style BVH in the training layout round-trips to 1e-6 rad", "[data][pose][bvh][real]") {
  const std::string root = test_data::real_data_root();
  if (root.empty()) {
    WARN("real data not found: skipped");
    return;
  }
  const std::string path = root + "/bandai-namco/dataset-2/data/dataset-2_walk_elderly_002.bvh";
  std::vector<MotionFile> files = {load_motion_file(path)};
  const std::vector<Recording> recs = make_recordings(files, FoldOptions{});
  const BodyModel& body = *recs[0].body;
  const Eigen::MatrixXd& y = recs[0].poses;
  const BvhFile written = parse_bvh(format_pose_bvh(body, body.decode_rotations(y), 30.0, "bandai"), "bandai.bvh");
  const BvhFile source = read_bvh(path);
  REQUIRE(written.joints.size() == source.joints.size());
  for (std::size_t j = 0; j < source.joints.size(); ++j) {
    CHECK(written.joints[j].name == source.joints[j].name);
    CHECK(written.joints[j].channels == source.joints[j].channels);  // Xpos Ypos Zpos Zrot Xrot Yrot
    if (source.joints[j].name != "Hips") CHECK((written.joints[j].offset - source.joints[j].offset).norm() < 1e-6);
  }
  CHECK(written.frame_time == Approx(1.0 / 30).epsilon(1e-8));
  const int hips = written.joint_index("Hips");
  const double height_cm = written.frames(0, written.joints[static_cast<std::size_t>(hips)].first_channel + 1);
  CHECK(height_cm > 80);   // a standing adult's pelvis, in the file's centimetres
  CHECK(height_cm < 110);
  const Motion back = motion_from_bvh(written, 10.0);
  CHECK((body.encode(back) - y).cwiseAbs().maxCoeff() < 1e-6);
}
