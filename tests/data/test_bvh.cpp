#include <catch2/catch.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>

#include "helpers.hpp"
#include "manitrack/data/bvh.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/data/kinematics.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack::data;
using Catch::Matchers::Contains;

namespace {

Eigen::Vector3d pos(const GlobalPose& g, int f, int j) { return g.positions.block<1, 3>(f, 3 * j).transpose(); }

void check_chain_fk(const std::string& text) {
  const BvhFile bvh = parse_bvh(text, "chain.bvh");
  REQUIRE(bvh.joints.size() == 3);
  CHECK(bvh.joints[1].parent == 0);
  CHECK(bvh.joints[2].parent == 1);
  CHECK(bvh.joints[2].has_end_site);
  CHECK(bvh.joints[2].end_site.isApprox(Eigen::Vector3d(0, 0, 2)));
  CHECK(bvh.channel_count == 12);
  CHECK(bvh.joints[0].channels[3] == Channel::Zrotation);
  CHECK(bvh.joints[0].channels[4] == Channel::Xrotation);
  CHECK(bvh.frames.rows() == 3);
  CHECK(bvh.fps() == Approx(30.0).epsilon(1e-4));

  const Motion m = motion_from_bvh(bvh, 10.0);  // file units -> mm x 10
  const GlobalPose g = forward_kinematics(m);
  // Frame 0: rest. root (1,2,3), a = root + (0,10,0), b = a + (5,0,0); x 10 mm.
  CHECK((pos(g, 0, 0) - Eigen::Vector3d(10, 20, 30)).norm() < 1e-9);
  CHECK((pos(g, 0, 1) - Eigen::Vector3d(10, 120, 30)).norm() < 1e-9);
  CHECK((pos(g, 0, 2) - Eigen::Vector3d(60, 120, 30)).norm() < 1e-9);
  // Frame 1: root Rz(90): (0,10,0) -> (-10,0,0); a Rx(90) keeps (5,0,0), then Rz -> (0,5,0).
  CHECK((pos(g, 1, 1) - Eigen::Vector3d(-90, 20, 30)).norm() < 1e-9);
  CHECK((pos(g, 1, 2) - Eigen::Vector3d(-90, 70, 30)).norm() < 1e-9);
  // Frame 2: intrinsic Z then X: Rz(90) Rx(90) (0,10,0) = (0,0,10); the extrinsic order
  // would give (-10,0,0).
  CHECK((pos(g, 2, 1) - Eigen::Vector3d(10, 20, 130)).norm() < 1e-9);
  CHECK((pos(g, 2, 2) - Eigen::Vector3d(10, 70, 130)).norm() < 1e-9);
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto p = s.find(from);
  REQUIRE(p != std::string::npos);
  return s.replace(p, from.size(), to);
}

void check_error(const std::string& text, const std::string& what) {
  try {
    parse_bvh(text, "bad.bvh");
    FAIL("expected an error containing: " << what);
  } catch (const manitrack::Error& e) {
    CHECK_THAT(e.what(), Contains("bad.bvh:") && Contains(what));
  }
}

}  // namespace

TEST_CASE("BVH forward kinematics matches hand-computed geometry (LF and CRLF)", "[data][bvh]") {
  SECTION("LF") { check_chain_fk(test_data::chain_bvh("\n")); }
  SECTION("CRLF") {
    check_chain_fk(test_data::chain_bvh("\r\n"));
    CHECK(parse_bvh(test_data::chain_bvh("\r\n"), "x").crlf);
  }
}

TEST_CASE("Per-frame position channels replace the OFFSET (Bandai convention)", "[data][bvh]") {
  const std::string text =
      "HIERARCHY\nROOT r\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      " JOINT c\n {\n  OFFSET 0 10 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      "  End Site\n  {\n   OFFSET 0 0 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n"
      "0 0 0 90 0 0 0 20 0 0 0 0\n";
  const GlobalPose g = forward_kinematics(motion_from_bvh(parse_bvh(text, "six.bvh"), 1.0));
  // c translation (0,20,0) (not the OFFSET 10) rotated by the root's Rz(90) -> (-20,0,0).
  CHECK((pos(g, 0, 1) - Eigen::Vector3d(-20, 0, 0)).norm() < 1e-9);
}

TEST_CASE("Malformed BVH gives an error naming the file and line", "[data][bvh]") {
  const std::string good = test_data::chain_bvh("\n");
  SECTION("truncated in the frames") {
    check_error(good.substr(0, good.size() - 12), "bad.bvh:26:");
  }
  SECTION("truncated: fewer frame lines than Frames:") {
    check_error(replace(good, "Frames: 3", "Frames: 4"), "found only 3");
  }
  SECTION("truncated in the hierarchy") { check_error(good.substr(0, 120), "truncated"); }
  SECTION("wrong channel count in a frame line") {
    check_error(replace(good, "1 2 3 90 0 0 0 90 0 0 0 0", "1 2 3 90 0 0 0 90 0 0 0"), "bad.bvh:25: frame 1 has 11 values");
  }
  SECTION("extra value in a frame line") {
    check_error(replace(good, "1 2 3 90 0 0 0 90 0 0 0 0", "1 2 3 90 0 0 0 90 0 0 0 0 7"), "bad.bvh:25:");
  }
  SECTION("bad number in a frame") { check_error(replace(good, "1 2 3 90 90", "1 2 3 9x0 90"), "bad.bvh:26: frame 2, value 4"); }
  SECTION("bad number in an OFFSET") { check_error(replace(good, "OFFSET 5 0 0", "OFFSET 5 zero 0"), "bad.bvh:12:"); }
  SECTION("CHANNELS count does not match the names") {
    check_error(replace(good, "CHANNELS 3 Zrotation Xrotation Yrotation\n\t\tJOINT",
                        "CHANNELS 4 Zrotation Xrotation Yrotation\n\t\tJOINT"),
                "bad.bvh:10:");
  }
  SECTION("unknown channel name") { check_error(replace(good, "Xrotation Yrotation\n\t\tJOINT", "Wrotation Yrotation\n\t\tJOINT"), "channel names"); }
  SECTION("missing MOTION") { check_error(replace(good, "MOTION", "MOTON"), "bad.bvh:21: expected MOTION"); }
  SECTION("empty") { check_error("", "empty file"); }
  SECTION("not a number in the frame time") { check_error(replace(good, "0.0333333", "fast"), "bad.bvh:23:"); }
  SECTION("nan is not accepted as a channel value") { check_error(replace(good, "1 2 3 90 90", "1 2 3 nan 90"), "finite number"); }
}

TEST_CASE("A channel set other than 0, 3 rotations or 6 is rejected by the kinematics", "[data][bvh]") {
  const std::string text = replace(test_data::chain_bvh("\n"), "CHANNELS 3 Zrotation Xrotation Yrotation\n\t\tJOINT b",
                                   "CHANNELS 3 Zrotation Xrotation Xrotation\n\t\tJOINT b");
  const BvhFile bvh = parse_bvh(text, "x.bvh");
  CHECK_THROWS_WITH(motion_from_bvh(bvh, 1.0), Contains("joint 'a'"));
}

TEST_CASE("Resampling 120 -> 30 fps keeps every 4th frame and slerps in between", "[data][kinematics]") {
  Motion m = motion_from_bvh(parse_bvh(test_data::chain_bvh("\n"), "x.bvh"), 1.0);
  // Build a 9-frame motion at 120 fps: root rotating about Y by 10 deg per frame.
  m = select_frames(m, 0, 0, 1);
  m.rotations = m.rotations.replicate(9, 1).eval();
  m.translations = m.translations.replicate(9, 1).eval();
  for (int f = 0; f < 9; ++f) {
    const Eigen::Quaterniond q(Eigen::AngleAxisd(f * 10.0 * M_PI / 180, Eigen::Vector3d::UnitY()));
    m.rotations.block<1, 4>(f, 0) << q.w(), q.x(), q.y(), q.z();
    m.translations(f, 0) = f;  // root x moves 1 per frame
  }
  m.fps = 120.0;
  const Motion r = resample(m, 30.0);
  REQUIRE(r.frames() == 3);  // t = 0, 1/30, 2/30 s = frames 0, 4, 8
  CHECK(r.fps == 30.0);
  for (int k = 0; k < 3; ++k) {
    const Eigen::Quaterniond q(r.rotations(k, 0), r.rotations(k, 1), r.rotations(k, 2), r.rotations(k, 3));
    CHECK(Eigen::AngleAxisd(q).angle() * 180 / M_PI == Approx(40.0 * k).margin(1e-9));
    CHECK(r.translations(k, 0) == Approx(4.0 * k));
  }
  // Up-sampling by 2 puts a slerp midpoint between frames 0 and 1: 5 deg.
  const Motion up = resample(m, 240.0);
  CHECK(up.frames() == 17);
  const Eigen::Quaterniond mid(up.rotations(1, 0), up.rotations(1, 1), up.rotations(1, 2), up.rotations(1, 3));
  CHECK(Eigen::AngleAxisd(mid).angle() * 180 / M_PI == Approx(5.0).margin(1e-9));
  CHECK(up.translations(1, 0) == Approx(0.5));
}

TEST_CASE("Every BVH file in the shared data parses", "[data][bvh][real]") {
  const std::string root = test_data::real_data_root();
  if (root.empty()) {
    WARN("real data not found ($MANITRACK_DATA or ../shared/data): skipped");
    return;
  }
  int n = 0;
  long frames = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(root)) {
    if (e.path().extension() != ".bvh") continue;
    INFO(e.path().string());
    const BvhFile b = read_bvh(e.path().string());
    CHECK(b.frames.rows() > 0);
    CHECK(b.frames.cols() == b.channel_count);
    frames += b.frames.rows();
    ++n;
  }
  CHECK(n > 0);
  WARN("parsed " << n << " BVH files, " << frames << " frames");
}

TEST_CASE("One real file of each source: structure, units, frame rate", "[data][bvh][real]") {
  const std::string root = test_data::real_data_root();
  if (root.empty()) {
    WARN("real data not found: skipped");
    return;
  }
  SECTION("Bandai Namco dataset-2 (6 channels per joint, cm, 30 fps)") {
    const std::string p = root + "/bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh";
    const BvhFile b = read_bvh(p);
    CHECK(b.joints.size() == 22);
    CHECK(b.joints[0].name == "joint_Root");
    for (const auto& j : b.joints) CHECK(j.channels.size() == 6);
    CHECK(b.joints[0].channels[3] == Channel::Zrotation);
    CHECK(b.joints[0].channels[5] == Channel::Yrotation);
    const MotionFile mf = load_motion_file(p);
    CHECK(mf.source == "bandai-2");
    CHECK(mf.activity == "walk");
    CHECK(mf.subject == "normal");
    CHECK(mf.take == "001");
    CHECK(mf.motion.fps == Approx(30.0).epsilon(1e-4));
    const GlobalPose g = forward_kinematics(mf.motion);
    const int hips = mf.motion.skeleton->index_of("Hips"), toes = mf.motion.skeleton->index_of("Toes_L");
    // Hips ~93 cm above the floor, toes near it: mm.
    CHECK(g.positions(0, 3 * hips + 1) == Approx(931.5).margin(20));
    CHECK(g.positions(0, 3 * toes + 1) == Approx(45).margin(40));
  }
  SECTION("CMU cgspeed-daz (3 channels, root 6, cm, 120 fps resampled to 30)") {
    const std::string p = root + "/cmu-mocap/cgspeed-daz/07_01.bvh";
    const BvhFile b = read_bvh(p);
    CHECK(b.joints[0].name == "hip");
    CHECK(b.joints[0].channels.size() == 6);
    CHECK(b.joints[1].channels.size() == 3);
    CHECK(b.fps() == Approx(120.0).epsilon(1e-3));
    const MotionFile mf = load_motion_file(p);
    CHECK(mf.source == "cmu-daz");
    CHECK(mf.subject == "07");
    CHECK(mf.motion.frames() == (b.frames.rows() - 1) / 4 + 1);
    const GlobalPose g = forward_kinematics(mf.motion);
    const auto& s = *mf.motion.skeleton;
    const double hip_y = g.positions(0, 3 * s.index_of("hip") + 1), foot_y = g.positions(0, 3 * s.index_of("lFoot") + 1);
    CHECK(hip_y - foot_y == Approx(800).margin(100));  // leg ~80 cm
  }
  SECTION("CMU cgspeed-mb (ASF units, CRLF and LF)") {
    const BvhFile crlf = read_bvh(root + "/cmu-mocap/cgspeed-mb/16_11.bvh");
    CHECK(crlf.crlf);
    const BvhFile lf = read_bvh(root + "/cmu-mocap/cgspeed-mb/CMU_13_29.bvh");
    CHECK_FALSE(lf.crlf);
    CHECK(lf.joint_index("LHipJoint") >= 0);
    const MotionFile mf = load_motion_file(root + "/cmu-mocap/cgspeed-mb/CMU_13_29.bvh");
    CHECK(mf.source == "cmu-mb");
    const GlobalPose g = forward_kinematics(mf.motion);
    const auto& s = *mf.motion.skeleton;
    const double leg = (g.positions.block<1, 3>(0, 3 * s.index_of("LeftUpLeg")) -
                        g.positions.block<1, 3>(0, 3 * s.index_of("LeftFoot"))).norm();
    CHECK(leg == Approx(16.7 * 56.444).epsilon(0.08));  // hip-to-ankle ~16.7 ASF units
  }
}
