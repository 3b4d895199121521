#include <catch2/catch.hpp>

#include <cmath>

#include "manitrack/data/history.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack;
using data::HistoryBuffer;
using data::ObservationHistory;

namespace {

// A buffer's feature of frame t against row t of the whole stream's features: missing where it is
// missing, equal elsewhere (both compute a direction block with the same arithmetic).
void check_same_feature(const Eigen::VectorXd& z, const Eigen::MatrixXd& whole, Eigen::Index t) {
  for (Eigen::Index j = 0; j < z.size(); ++j) {
    if (std::isnan(whole(t, j))) {
      CHECK(std::isnan(z[j]));
    } else {
      CHECK(z[j] == whole(t, j));
    }
  }
}

}  // namespace

TEST_CASE("history features read s_{t+o} with the index clamped at the sequence edges") {
  Eigen::MatrixXd s(5, 1);
  s << 10, 11, 12, 13, 14;
  const Eigen::MatrixXd f = ObservationHistory({0, -2, 1}).features(s);
  REQUIRE(f.rows() == 5);
  REQUIRE(f.cols() == 3);
  Eigen::MatrixXd expected(5, 3);
  expected << 10, 10, 11,   // no history yet: the first frame stands in for frames -2 and -1
      11, 10, 12,           //
      12, 10, 13,           //
      13, 11, 14,           //
      14, 12, 14;           // no future at the end: the last frame stands in
  CHECK(f == expected);
}

TEST_CASE("history features of a concatenation never read across a part boundary") {
  Eigen::MatrixXd s(6, 1);
  s << 0, 1, 2, 100, 101, 102;
  const Eigen::MatrixXd f = ObservationHistory({0, -1}).features(s, {0, 3});
  CHECK(f(3, 1) == 100);  // the second part's first frame has no past inside its part
  CHECK(f(2, 1) == 1);
  CHECK(f(4, 1) == 100);
}

TEST_CASE("a history buffer gives the same features one frame at a time as the whole stream") {
  Eigen::MatrixXd s = Eigen::MatrixXd::Random(25, 3);
  s(7, 1) = std::nan("");  // a missing value stays missing in every feature that reads it
  const ObservationHistory h({0, -4, -8});
  const Eigen::MatrixXd whole = h.features(s);
  HistoryBuffer buffer(h, 3);
  Eigen::VectorXd z(9);
  for (int pass = 0; pass < 2; ++pass) {  // reset() starts a new stream
    buffer.reset();
    for (Eigen::Index t = 0; t < s.rows(); ++t) {
      buffer.push(s.row(t).transpose(), z);
      check_same_feature(z, whole, t);
    }
  }
}

TEST_CASE("observation histories refuse what they cannot honour") {
  CHECK_THROWS_WITH(HistoryBuffer(ObservationHistory({-6, 0, 6}), 2), Catch::Contains("future frames"));
  CHECK_THROWS_WITH(ObservationHistory::parse("0,-4,x", "cfg.ini:3: [train] readout_history"),
                    Catch::Contains("cfg.ini:3: [train] readout_history") && Catch::Contains("'0,-4,x'"));
  CHECK_THROWS_WITH(ObservationHistory::parse("0,0", "here"), Catch::Contains("twice"));
  CHECK_THROWS_WITH(ObservationHistory::parse("", "here"), Catch::Contains("here: observation history: expected at least one"));
  CHECK_THROWS_WITH(ObservationHistory::parse("0,-100000", "here"), Catch::Contains("within"));
  const ObservationHistory h = ObservationHistory::parse(" 0, -4 ,-8", "here");
  CHECK(h.to_string() == "0,-4,-8");
  CHECK(h.causal());
  CHECK(h.past() == 8);
  CHECK(ObservationHistory::parse("-6,0,6", "here").future() == 6);
}

TEST_CASE("a direction item reads the unit direction of the last L frames' change, scaled and floored") {
  const double scale = ObservationHistory::kDirectionScale, floor = ObservationHistory::kDirectionFloor;
  Eigen::MatrixXd s(6, 2);
  s << 0, 0,     //
      30, 40,    // |change from frame 0| = 50 > floor: a unit vector
      3, 4,      // |change from frame 1| = 45
      6, 8,      // |change from frame 2| = 5 < floor: shortened, divided by the floor
      6, 8,      // no change
      100, 0;
  const ObservationHistory h = ObservationHistory::parse("d1,0", "here");
  CHECK(h.to_string() == "0,d1");  // frame blocks first, whatever the order in the text
  CHECK(h.size() == 2);
  CHECK(h.past() == 1);
  CHECK(h.causal());
  CHECK_FALSE(h.is_current_only());
  const Eigen::MatrixXd f = h.features(s);
  REQUIRE(f.cols() == 4);
  CHECK(f.leftCols(2) == s);
  CHECK(f.row(0).tail(2).isZero());  // no history yet: the first frame is its own past
  CHECK(f(1, 2) == Approx(scale * 0.6));
  CHECK(f(1, 3) == Approx(scale * 0.8));
  CHECK(f.row(1).tail(2).norm() == Approx(scale));
  CHECK(f(2, 2) == Approx(scale * -27.0 / 45.0));
  CHECK(f(3, 2) == Approx(scale * 3.0 / floor));
  CHECK(f(3, 3) == Approx(scale * 4.0 / floor));
  CHECK(f.row(4).tail(2).isZero());
  // The same curved motion (an arc of radius 400 degrees) done at two speeds: the raw change of the
  // last frame differs by a factor 2, its direction only by half the chord's turn (0.025 rad). A
  // constant offset (a remounted sensor) cancels.
  Eigen::MatrixXd slow(41, 2), fast(21, 2);
  for (int t = 0; t <= 40; ++t) slow.row(t) << 400 * std::cos(0.05 * t), 400 * std::sin(0.05 * t);
  for (int t = 0; t <= 20; ++t) fast.row(t) = slow.row(2 * t);
  const ObservationHistory d1 = ObservationHistory::parse("0,d1", "here");
  const Eigen::MatrixXd fs = d1.features(slow), ff = d1.features(fast);
  for (int t = 1; t <= 20; ++t) {
    const Eigen::Vector2d a = fs.row(2 * t).tail(2), b = ff.row(t).tail(2);  // the same point of the arc
    CHECK((slow.row(2 * t) - slow.row(2 * t - 1)).norm() == Approx(0.5 * (fast.row(t) - fast.row(t - 1)).norm()).epsilon(1e-3));
    CHECK(a.norm() == Approx(scale));  // both changes are above the floor: unit directions
    CHECK(b.norm() == Approx(scale));
    CHECK(std::acos(std::min(1.0, a.dot(b) / (scale * scale))) == Approx(0.025).margin(1e-6));
  }
  CHECK((d1.features(slow.array() + 7.0).rightCols(2) - fs.rightCols(2)).cwiseAbs().maxCoeff() < 1e-9);

  SECTION("a stream gives the same features one frame at a time, missing values included") {
    Eigen::MatrixXd r = 20 * Eigen::MatrixXd::Random(30, 3);
    r(9, 2) = std::nan("");
    const ObservationHistory hist = ObservationHistory::parse("0,-4,d3,d8", "here");
    REQUIRE(hist.past() == 8);
    const Eigen::MatrixXd whole = hist.features(r);
    REQUIRE(whole.cols() == 12);
    HistoryBuffer buffer(hist, 3);
    Eigen::VectorXd z(12);
    for (Eigen::Index t = 0; t < r.rows(); ++t) {
      buffer.push(r.row(t).transpose(), z);
      check_same_feature(z, whole, t);
    }
    // Frame 9's missing value: its d3 block is missing whole (frames 9 and 12 read it too).
    CHECK(whole.row(9).segment(6, 3).array().isNaN().all());
    CHECK(whole.row(12).segment(6, 3).array().isNaN().all());
    CHECK(whole.row(11).segment(6, 3).allFinite());
  }
  SECTION("refusals name the item") {
    CHECK_THROWS_WITH(ObservationHistory::parse("0,d0", "here"), Catch::Contains("d0") && Catch::Contains("1..300"));
    CHECK_THROWS_WITH(ObservationHistory::parse("0,d-8", "here"), Catch::Contains("direction items dL"));
    CHECK_THROWS_WITH(ObservationHistory::parse("0,d8,d8", "here"), Catch::Contains("d8 is given twice"));
    CHECK_THROWS_WITH(ObservationHistory::parse("0,dx", "here"), Catch::Contains("'0,dx'"));
    for (const char* bad : {"0,d 8", "0,d+8", "0,d", "0,D8", "0,d8x"})
      CHECK_THROWS_WITH(ObservationHistory::parse(bad, "here"), Catch::Contains("direction items dL"));
    CHECK_THROWS_WITH(ObservationHistory::parse("d8", "here"), Catch::Contains("at least one frame offset"));
  }
}
