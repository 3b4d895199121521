#include <catch2/catch.hpp>

#include <cmath>

#include "manitrack/data/history.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack;
using data::HistoryBuffer;
using data::ObservationHistory;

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
      for (Eigen::Index j = 0; j < 9; ++j) {
        if (std::isnan(whole(t, j))) {
          CHECK(std::isnan(z[j]));
        } else {
          CHECK(z[j] == whole(t, j));
        }
      }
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
