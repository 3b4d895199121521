#include <catch2/catch.hpp>

#include <cmath>

#include "manitrack/evaluation/idle.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack::evaluation;

TEST_CASE("idle frames are the leading and trailing near-standing runs of each recording") {
  Eigen::VectorXd d(12);
  //    recording 0 (0-5)      | recording 1 (6-11)
  d << 1, 2, 9, 1, 2, 3, /**/ 9, 1, 9, 9, 2, 1;
  const auto idle = mark_idle(d, {0, 6}, 5.0);
  // Recording 0: 0-1 lead, 3-5 trail (frame 3 is below 5 and joins the trailing run).
  // Recording 1: nothing leads (frame 6 is 9); 10-11 trail; frame 7 dips below 5 mid-way and
  // stays scored.
  REQUIRE(idle == std::vector<char>{1, 1, 0, 1, 1, 1, 0, 0, 0, 0, 1, 1});
}

TEST_CASE("a recording that never leaves the standing pose is idle throughout") {
  Eigen::VectorXd d = Eigen::VectorXd::Constant(4, 1.0);
  REQUIRE(mark_idle(d, {0}, 5.0) == std::vector<char>{1, 1, 1, 1});
  // Threshold 0 disables idle frames.
  REQUIRE(mark_idle(d, {0}, 0.0) == std::vector<char>{0, 0, 0, 0});
}

TEST_CASE("a NaN distance ends an idle run") {
  Eigen::VectorXd d(4);
  d << 1, std::nan(""), 9, 1;
  REQUIRE(mark_idle(d, {0}, 5.0) == std::vector<char>{1, 0, 0, 1});
}

TEST_CASE("bad recording starts are an error") {
  Eigen::VectorXd d = Eigen::VectorXd::Zero(5);
  REQUIRE_THROWS_AS(mark_idle(d, {1}, 5.0), manitrack::Error);
  REQUIRE_THROWS_AS(mark_idle(d, {0, 7}, 5.0), manitrack::Error);
  REQUIRE_THROWS_AS(mark_idle(d, {0, 3, 2}, 5.0), manitrack::Error);
}
