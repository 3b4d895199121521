// Reproducers of issue 13 ("hardened inputs"), data side: each failed (crash, unbounded memory,
// silent wrong value) before its fix. Inputs are generated here and kept small.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <filesystem>
#include <functional>
#include <fstream>
#include <limits>

#include "manitrack/data/bvh.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/data/kinematics.hpp"
#include "manitrack/data/sensor_csv.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack::data;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const manitrack::Error& e) {
    return e.what();
  }
  return "(no error)";
}

// A chain of `depth` nested joints, three rotation channels each, and `frames` frames.
std::string nested_bvh(int depth, int frames, const std::string& frame_time = "0.0333333") {
  std::string t = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
  for (int i = 0; i < depth; ++i)
    t += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
  t += "End Site\n{\nOFFSET 0 1 0\n}\n";
  for (int i = 0; i <= depth; ++i) t += "}\n";
  t += "MOTION\nFrames: " + std::to_string(frames) + "\nFrame Time: " + frame_time + "\n";
  for (int f = 0; f < frames; ++f) {
    for (int c = 0; c < 3 * (depth + 1); ++c) t += c ? " 0" : "0";
    t += "\n";
  }
  return t;
}

struct TempDir {
  fs::path dir = fs::temp_directory_path() / ("manitrack-hardening-" + std::to_string(::getpid()));
  TempDir() { fs::create_directories(dir); }
  ~TempDir() { fs::remove_all(dir); }
};

const std::vector<std::string> kNames = {"la", "ra"};

}  // namespace

TEST_CASE("BVH: deep nesting parses without exhausting the stack (was SIGSEGV at 20,000)", "[data][bvh][hardening]") {
  const BvhFile bvh = parse_bvh(nested_bvh(50000, 1), "deep.bvh");
  REQUIRE(bvh.joints.size() == 50001);
  CHECK(bvh.joints.back().parent == 49999);
  CHECK(bvh.joints.back().has_end_site);
  CHECK(bvh.channel_count == 150003);
  // An unclosed block still names the line.
  std::string open = nested_bvh(3, 1);
  open.erase(open.find("}\n}\n}\n}\nMOTION"), 2);
  CHECK_THAT(error_of([&] { parse_bvh(open, "open.bvh"); }), Contains("open.bvh:") && Contains("MOTION"));
}

TEST_CASE("BVH: frame time and frame count are bounded before any allocation", "[data][bvh][hardening]") {
  CHECK_THAT(error_of([] { parse_bvh(nested_bvh(2, 3, "1000"), "slow.bvh"); }),
             Contains("slow.bvh:") && Contains("frame time 1000") && Contains("above the limit"));
  CHECK_THAT(error_of([] { parse_bvh(nested_bvh(2, 3, "100"), "slow.bvh"); }), Contains("above the limit"));
  // 'Frames: 10^15' in a file of a few hundred bytes: refused, not a 10^15-frame allocation.
  std::string huge = nested_bvh(2, 1);
  huge.replace(huge.find("Frames: 1"), 9, "Frames: 1000000000000000");
  CHECK_THAT(error_of([&] { parse_bvh(huge, "huge.bvh"); }), Contains("huge.bvh:") && Contains("cannot fit"));
  // Exactly fitting counts still parse.
  CHECK(parse_bvh(nested_bvh(2, 5), "ok.bvh").frames.rows() == 5);
}

TEST_CASE("Resampling is bounded: upsampling beyond 10x is an error naming both rates", "[data][bvh][hardening]") {
  const BvhFile bvh = parse_bvh(nested_bvh(1, 37, "1"), "onefps.bvh");  // 1 fps, allowed by the reader
  const Motion m = motion_from_bvh(bvh, 10.0);
  CHECK_THAT(error_of([&] { resample(m, 30.0); }), Contains("resample") && Contains("30.000000 fps") &&
                                                    Contains("more than 10 times"));
  const Motion ok = resample(m, 5.0);  // 5x: fine
  CHECK(ok.frames() == 181);
}

TEST_CASE("Readers refuse directories and unreadable files with the reason", "[data][hardening]") {
  TempDir t;
  const std::string dir = t.dir.string();
  CHECK_THAT(error_of([&] { read_bvh(dir); }), Contains(dir + ": is a directory, expected a BVH file (Is a directory)"));
  CHECK_THAT(error_of([&] { read_sensor_csv(dir, kNames, Observation::PitchRoll); }),
             Contains("is a directory, expected a sensor CSV"));
  CHECK_THAT(error_of([&] { read_manifest(dir); }), Contains("is a directory, expected a manifest CSV"));
  CHECK_THAT(error_of([&] { read_bvh(dir + "/absent.bvh"); }), Contains("cannot open BVH file (No such file or directory)"));
  const fs::path locked = t.dir / "locked.bvh";
  std::ofstream(locked) << nested_bvh(1, 1);
  fs::permissions(locked, fs::perms::none);
  if (::geteuid() != 0) {  // root reads anything
    CHECK_THAT(error_of([&] { read_bvh(locked.string()); }), Contains("cannot open BVH file (Permission denied)"));
  }
}

TEST_CASE("Sensor CSV: values outside the documented ranges name file:line:column", "[data][csv][hardening]") {
  const std::string head = "frame,la.pitch,la.roll,ra.pitch,ra.roll\n";
  auto err = [&](const std::string& row) {
    return error_of([&] { parse_sensor_csv(head + "0,1,2,3,4\n" + row + "\n", "in.csv", kNames, Observation::PitchRoll); });
  };
  CHECK_THAT(err("1,1e100,2,3,4"), Contains("in.csv:3:2: pitch of sensor 'la' must be in [-180, 180] degrees (nominally [-90, 90]), found 1e100"));
  CHECK_THAT(err("1,1,2,3,-360.5"), Contains("in.csv:3:5: roll of sensor 'ra' must be in [-360, 360]"));
  CHECK_THAT(err("1,180.01,2,3,4"), Contains("in.csv:3:2:"));
  // The limits themselves are accepted, so are noisy values just past the nominal range (a
  // virtual sensor's roll of 182 degrees) and a missing value.
  const SensorStream ok = parse_sensor_csv(head + "0,180,360,-180,-360\n1,,,91,-182.4\n", "in.csv", kNames, Observation::PitchRoll);
  CHECK(ok.observations(0, 0) == 180);
  CHECK(ok.observations(1, 3) == -182.4);
  CHECK(std::isnan(ok.observations(1, 0)));
  // Quaternions and gravity vectors too large to normalise.
  const std::string qhead = "frame,la.qw,la.qx,la.qy,la.qz,ra.pitch,ra.roll\n";
  CHECK_THAT(error_of([&] { parse_sensor_csv(qhead + "0,1e300,1e300,0,0,1,2\n", "q.csv", kNames, Observation::PitchRoll); }),
             Contains("q.csv:2:2: quaternion of sensor 'la' is too large"));
}

TEST_CASE("Sensor CSV: frame cells keep their value or are refused", "[data][csv][hardening]") {
  const std::string head = "frame,la.pitch,la.roll,ra.pitch,ra.roll\n";
  const SensorStream s =
      parse_sensor_csv(head + "9223372036854775807,1,2,3,4\n-5,1,2,3,4\n", "in.csv", kNames, Observation::PitchRoll);
  REQUIRE(s.frames.size() == 2);
  CHECK(s.frames[0] == std::numeric_limits<long long>::max());
  CHECK(s.frames[1] == -5);
  for (const char* bad : {"1e30", "1.5", "9223372036854775808", "0x10", "3 4"}) {
    INFO(bad);
    CHECK_THAT(error_of([&] { parse_sensor_csv(head + bad + ",1,2,3,4\n", "in.csv", kNames, Observation::PitchRoll); }),
               Contains("in.csv:2:1: expected a frame number"));
  }
  // A time column stays a real number.
  const SensorStream t = parse_sensor_csv("time,la.pitch,la.roll,ra.pitch,ra.roll\n0.5,1,2,3,4\n", "t.csv", kNames,
                                          Observation::PitchRoll);
  CHECK(t.index[0] == 0.5);
  CHECK(t.frames.empty());
}

TEST_CASE("Sensor CSV: only sensor-set problems are SensorSetMismatch", "[data][csv][hardening]") {
  auto is_mismatch = [](const std::string& text) {
    try {
      parse_sensor_csv(text, "in.csv", kNames, Observation::PitchRoll);
    } catch (const SensorSetMismatch&) {
      return 1;
    } catch (const manitrack::Error&) {
      return 0;
    }
    return -1;
  };
  CHECK(is_mismatch("frame,la.pitch,la.roll,xx.pitch,xx.roll\n") == 1);  // unknown sensor
  CHECK(is_mismatch("frame,la.pitch,la.roll\n") == 1);                   // expected sensor absent
  CHECK(is_mismatch("frame,la.pitch,la.roll,ra.pitch,ra.roll\n0,x,1,2,3\n") == 0);
  CHECK(is_mismatch("frame,la.pitch,la.roll,ra.pitch,ra.roll\n0,1,2\n") == 0);
  CHECK(is_mismatch("frame,la.pitch,la.roll,ra.pitch,ra.roll\n0,1,2,3,4\n") == -1);
}

TEST_CASE("Manifest: frame ranges are parsed in their type and must not be empty", "[data][hardening]") {
  const std::string head = "file,subject,activity,take,first,last\n";
  CHECK(parse_manifest(head + "a.bvh,s,walk,1,2,9\n", "/m/manifest.csv").at(0).last == 9);
  CHECK_THAT(error_of([&] { parse_manifest(head + "a.bvh,s,walk,1,99999999999999999999,\n", "m.csv"); }),
             Contains("m.csv:2:5: expected a frame index"));
  CHECK_THAT(error_of([&] { parse_manifest(head + "a.bvh,s,walk,1, 3,\n", "m.csv"); }), Contains("m.csv:2:5:"));
  CHECK_THAT(error_of([&] { parse_manifest(head + "a.bvh,s,walk,1,9,2\n", "m.csv"); }), Contains("is empty"));
}

#include "manitrack/data/pose.hpp"
#include "manitrack/sdk/archive.hpp"

TEST_CASE("Body model state: parents and reference rotations are checked before use", "[data][hardening]") {
  // Found by fuzz_model: a stored parent index of 1e300 was cast to int (undefined), a zero
  // reference quaternion decoded to NaN rotations.
  auto archive = [](double parent, double ref_w) {
    manitrack::StateArchive ar;
    ar.put("body.format", 1);
    ar.put("body.skeleton.names", "a\nb");
    Eigen::MatrixXd parents(2, 1);
    parents << -1, parent;
    ar.put("body.skeleton.parents", parents);
    ar.put("body.skeleton.offsets", Eigen::MatrixXd::Zero(2, 3).eval());
    ar.put("body.skeleton.end_sites", Eigen::MatrixXd::Zero(2, 3).eval());
    ar.put("body.skeleton.mm_per_unit", 10.0);
    ar.put("body.joint_set", "a\nb");
    Eigen::MatrixXd ref = Eigen::MatrixXd::Zero(1, 8);
    ref(0, 0) = 1;
    ref(0, 4) = ref_w;
    ar.put("body.reference", ref);
    return ar;
  };
  CHECK_NOTHROW(BodyModel::load(archive(0, 1)));
  for (double bad : {1e300, -2.0, 0.5, 1.0}) {
    INFO(bad);
    CHECK_THAT(error_of([&] { BodyModel::load(archive(bad, 1)); }), Contains("must have an earlier joint as parent"));
  }
  CHECK_THAT(error_of([&] { BodyModel::load(archive(0, 0)); }), Contains("is not a unit quaternion"));
}
