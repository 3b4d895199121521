#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <sstream>

#include "manitrack/data/rotation.hpp"
#include "manitrack/data/sensor_csv.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack::data;
using Catch::Matchers::Contains;

namespace {

const std::vector<std::string> kNames = {"la", "ra"};

void check_error(const std::string& text, const std::string& where, const std::string& what) {
  try {
    parse_sensor_csv(text, "in.csv", kNames, Observation::PitchRoll);
    FAIL("expected an error: " << what);
  } catch (const manitrack::Error& e) {
    CHECK_THAT(e.what(), Contains("in.csv:" + where) && Contains(what));
  }
}

}  // namespace

TEST_CASE("Sensor CSV: pitch/roll columns in any order, LF and CRLF", "[data][csv]") {
  for (const char* eol : {"\n", "\r\n"}) {
    const std::string text = std::string("frame,ra.roll,ra.pitch,la.pitch,la.roll") + eol + "0,1,2,3,4" + eol +
                             "1,5,6,7,8" + eol + eol;
    const SensorStream s = parse_sensor_csv(text, "in.csv", kNames, Observation::PitchRoll);
    REQUIRE(s.observations.rows() == 2);
    CHECK(s.index_column == "frame");
    CHECK(s.index[1] == 1);
    // Expected order: la.pitch, la.roll, ra.pitch, ra.roll.
    CHECK(s.observations.row(0) == Eigen::RowVector4d(3, 4, 2, 1));
    CHECK(s.observations.row(1) == Eigen::RowVector4d(7, 8, 6, 5));
  }
}

TEST_CASE("Sensor CSV: dropouts stay NaN, never 0", "[data][csv]") {
  const std::string text =
      "time,la.pitch,la.roll,ra.qw,ra.qx,ra.qy,ra.qz\n"
      "0.0,,nan,1,0,0,0\n"
      "0.033,NaN,5,,0,0,0\n"
      "0.067,1.5,2.5,1,0,0,0\n";
  const SensorStream s = parse_sensor_csv(text, "in.csv", kNames, Observation::PitchRoll);
  CHECK(s.index_column == "time");
  CHECK(std::isnan(s.observations(0, 0)));
  CHECK(std::isnan(s.observations(0, 1)));
  CHECK(std::isnan(s.observations(1, 0)));
  CHECK(s.observations(1, 1) == 5.0);
  // A quaternion with a missing component is missing as a whole.
  CHECK(std::isnan(s.observations(1, 2)));
  CHECK(std::isnan(s.observations(1, 3)));
  CHECK(s.observations(2, 0) == 1.5);
  // Dropouts survive the conversion to gravity and the writer (empty cells) and back.
  const SensorStream g = parse_sensor_csv(text, "in.csv", kNames, Observation::Gravity);
  CHECK(std::isnan(g.observations(0, 0)));
  CHECK(std::isnan(g.observations(1, 4)));
  const SensorStream again = parse_sensor_csv(format_sensor_csv(s), "out.csv", kNames, Observation::PitchRoll);
  CHECK(std::isnan(again.observations(0, 0)));
  CHECK(again.observations(2, 1) == 2.5);
}

TEST_CASE("Sensor CSV: a quaternion (Z-up world) becomes the same pitch/roll", "[data][csv]") {
  // Sensor pitched 30 deg, rolled -40 deg, yaw 70 deg in the Z-up world.
  const Eigen::Quaterniond q = Eigen::AngleAxisd(70 * M_PI / 180, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(30 * M_PI / 180, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(-40 * M_PI / 180, Eigen::Vector3d::UnitX());
  char line[256];
  std::snprintf(line, sizeof line, "0,%.17g,%.17g,%.17g,%.17g,10,20\n", q.w(), q.x(), q.y(), q.z());
  const std::string text = std::string("frame,la.qw,la.qx,la.qy,la.qz,ra.pitch,ra.roll\n") + line;
  const SensorStream s = parse_sensor_csv(text, "in.csv", kNames, Observation::PitchRoll);
  CHECK(s.observations(0, 0) == Approx(30).margin(1e-9));
  CHECK(s.observations(0, 1) == Approx(-40).margin(1e-9));
  // The writer of virtual-sensor quaternions (Y-up internally) round-trips through it.
  Eigen::MatrixXd o(1, 8);
  const Eigen::Quaterniond q_yup = yup_to_zup().conjugate() * q;
  set_quat(o, 0, 0, q_yup);
  set_quat(o, 0, 1, q_yup);
  const SensorStream w = parse_sensor_csv(format_quaternion_csv(kNames, o), "q.csv", kNames, Observation::PitchRoll);
  CHECK(w.observations(0, 0) == Approx(30).margin(1e-9));
  CHECK(w.observations(0, 3) == Approx(-40).margin(1e-9));
  CHECK(pitch_roll_from_orientation(q_yup)[0] == Approx(30).margin(1e-9));
}

TEST_CASE("Sensor CSV errors name file:line:column and what was expected", "[data][csv]") {
  const std::string header = "frame,la.pitch,la.roll,ra.pitch,ra.roll\n";
  SECTION("empty file") { check_error("", "1:1:", "empty sensor CSV"); }
  SECTION("only blank lines") { check_error("\n\n", "1:1:", "empty sensor CSV"); }
  SECTION("missing header") { check_error("0,1,2,3,4\n", "1:1:", "'frame' or 'time'"); }
  SECTION("unknown sensor") {
    check_error("frame,la.pitch,la.roll,xx.pitch,xx.roll\n0,1,2,3,4\n", "1:4:", "unknown sensor 'xx'");
  }
  SECTION("unknown component") { check_error("frame,la.pitch,la.yaw,ra.pitch,ra.roll\n", "1:3:", "unknown component"); }
  SECTION("a sensor is missing") { check_error("frame,la.pitch,la.roll\n", "1:1:", "sensor 'ra' has no columns"); }
  SECTION("incomplete group") { check_error("frame,la.pitch,ra.pitch,ra.roll\n", "1:1:", "incomplete"); }
  SECTION("wrong column count") { check_error(header + "0,1,2,3,4\n1,1,2,3\n", "3:5:", "expected 5 cells"); }
  SECTION("not a number") { check_error(header + "0,1,2,3,4\n1,1,two,3,4\n", "3:3:", "found 'two'"); }
  SECTION("empty index") { check_error(header + ",1,2,3,4\n", "2:1:", "must not be empty"); }
  SECTION("missing file") {
    CHECK_THROWS_WITH(read_sensor_csv("/nonexistent/x.csv", kNames, Observation::PitchRoll), Contains("/nonexistent/x.csv"));
  }
}

#include <filesystem>

#include "manitrack/data/ground_truth.hpp"

TEST_CASE("SensorCsvReader: the header once, then one frame at a time, as parse_sensor_csv", "[data][csv]") {
  // Comments, blank lines (with spaces, CR) and a quaternion group: the incremental reader gives
  // the same frames, bit for bit, as the whole-file parser, with each frame's true line number.
  const std::string text =
      "# recorded on the bench\n\nframe,la.qw,la.qx,la.qy,la.qz,ra.pitch,ra.roll\r\n"
      "7,1,0,0,0,10,20\n  \t\n# a comment between frames\n8,0.9,0.1,0.2,0.3,,nan\r\n\r\n"
      "9,0.7,-0.1,0.5,0.2,-30,170\n";
  const SensorStream whole = parse_sensor_csv(text, "in.csv", kNames, Observation::PitchRoll);
  std::istringstream in(text);
  SensorCsvReader reader(in, "in.csv", kNames, Observation::PitchRoll);
  CHECK(reader.index_column() == "frame");
  CHECK(reader.line() == 3);  // the header's line
  SensorFrame f;
  std::vector<int> lines;
  Eigen::Index t = 0;
  while (reader.next(f)) {
    REQUIRE(t < whole.observations.rows());
    lines.push_back(f.line);
    CHECK(f.frame == whole.frames[static_cast<std::size_t>(t)]);
    CHECK(f.index == whole.index[t]);
    for (Eigen::Index c = 0; c < whole.observations.cols(); ++c) {
      const double a = f.observation[c], b = whole.observations(t, c);
      CHECK(((std::isnan(a) && std::isnan(b)) || a == b));
    }
    ++t;
  }
  CHECK(t == 3);
  CHECK(reader.frames_read() == 3);
  CHECK(lines == std::vector<int>{4, 7, 9});

  // Errors carry the true line number of the stream, not the line of a re-parsed snippet.
  std::istringstream bad("frame,la.pitch,la.roll,ra.pitch,ra.roll\n0,1,2,3,4\n\n# c\n1,1,2,x,4\n");
  SensorCsvReader r2(bad, "live", kNames, Observation::PitchRoll);
  CHECK(r2.next(f));
  try {
    r2.next(f);
    FAIL("expected an error");
  } catch (const manitrack::Error& e) {
    CHECK_THAT(e.what(), Contains("live:5:4: expected a number") && Contains("'ra.pitch', found 'x'"));
  }
  // An input without a header, and a header naming another sensor set.
  std::istringstream empty("# nothing\n\n");
  CHECK_THROWS_WITH(SensorCsvReader(empty, "e.csv", kNames, Observation::PitchRoll),
                    Contains("e.csv:1:1: empty sensor CSV"));
  std::istringstream other("\nframe,xx.pitch,xx.roll\n");
  CHECK_THROWS_AS(SensorCsvReader(other, "o.csv", kNames, Observation::PitchRoll), SensorSetMismatch);
}

TEST_CASE("Ground-truth files round trip (activity, pose, rotations, positions)", "[data][csv]") {
  GroundTruth g;
  g.activity = {"walk", "walk", "wave"};
  g.pose_labels = {"p.tilt_x", "p.tilt_z"};
  g.poses = Eigen::MatrixXd::Random(3, 2);
  g.joints = {"p", "q"};
  g.rotations = Eigen::MatrixXd::Random(3, 8);
  g.positions = Eigen::MatrixXd::Random(3, 6) * 1000;
  g.positions(1, 4) = std::numeric_limits<double>::quiet_NaN();
  const auto dir = std::filesystem::temp_directory_path() / "manitrack_test_truth";
  std::filesystem::create_directories(dir);
  write_ground_truth(dir.string(), g);
  const GroundTruth r = read_ground_truth(dir.string());
  CHECK(r.activity == g.activity);
  CHECK(r.joints == g.joints);
  CHECK(r.pose_labels == g.pose_labels);
  CHECK((r.poses - g.poses).cwiseAbs().maxCoeff() < 1e-8);
  CHECK((r.rotations - g.rotations).cwiseAbs().maxCoeff() < 1e-8);
  CHECK(std::isnan(r.positions(1, 4)));
  CHECK(std::abs(r.positions(2, 5) - g.positions(2, 5)) < 1e-5);
  std::ofstream(dir / "pose.csv") << "frame,a,b\n0,1,2\n1,1,x\n";
  CHECK_THROWS_WITH(read_ground_truth(dir.string()), Contains("pose.csv:3:3:"));
  std::filesystem::remove_all(dir);
}
