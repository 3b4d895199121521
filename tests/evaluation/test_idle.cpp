#include <catch2/catch.hpp>

#include <cmath>

#include "manitrack/evaluation/idle.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack::evaluation;

namespace {
IdleDistances distances(std::initializer_list<double> first, std::initializer_list<double> last,
                        std::initializer_list<double> standing) {
  IdleDistances d;
  d.to_first = Eigen::Map<const Eigen::VectorXd>(first.begin(), first.size());
  d.to_last = Eigen::Map<const Eigen::VectorXd>(last.begin(), last.size());
  d.to_standing = Eigen::Map<const Eigen::VectorXd>(standing.begin(), standing.size());
  return d;
}
}  // namespace

TEST_CASE("idle frames are the leading and trailing still runs of recordings that start/end standing") {
  // Recording 0 (frames 0-5) starts and ends near standing (to_standing 7 < 12): frames 0-1
  // have not moved from frame 0, frames 4-5 not from frame 5. Recording 1 (6-11) starts far
  // from standing (15 > 12, e.g. a run): no leading idle even though frame 7 is still; it
  // ends near standing: frames 10-11 are idle. Frame 8 dips back near frame 6 mid-way and
  // stays scored (only leading/trailing runs count).
  const IdleDistances d = distances(
      /*to first*/ {0, 2, 9, 9, 9, 9, /**/ 0, 1, 2, 9, 9, 9},
      /*to last */ {9, 9, 9, 5, 1, 0, /**/ 9, 9, 9, 9, 2, 0},
      /*to y0   */ {7, 7, 9, 9, 8, 7, /**/ 15, 15, 15, 9, 8, 8});
  const IdleOptions options;  // threshold 3, gate 12
  REQUIRE(mark_idle(d, {0, 6}, options) == std::vector<char>{1, 1, 0, 0, 1, 1, 0, 0, 0, 0, 1, 1});
  // Threshold 0 disables idle frames.
  IdleOptions off;
  off.threshold_deg = 0;
  REQUIRE(mark_idle(d, {0, 6}, off) == std::vector<char>(12, 0));
  // A looser gate admits recording 1's start as well.
  IdleOptions loose;
  loose.standing_gate_deg = 20;
  REQUIRE(mark_idle(d, {0, 6}, loose) == std::vector<char>{1, 1, 0, 0, 1, 1, 1, 1, 1, 0, 1, 1});
}

TEST_CASE("a recording that never moves is idle throughout, each frame counted once") {
  const IdleDistances d = distances({0, 1, 1, 1}, {1, 1, 1, 0}, {5, 5, 5, 5});
  REQUIRE(mark_idle(d, {0}, IdleOptions{}) == std::vector<char>{1, 1, 1, 1});
}

TEST_CASE("a NaN distance ends an idle run") {
  const IdleDistances d = distances({0, std::nan(""), 1, 1}, {9, 9, 9, 0}, {5, 5, 5, 5});
  REQUIRE(mark_idle(d, {0}, IdleOptions{}) == std::vector<char>{1, 0, 0, 1});
}

TEST_CASE("bad recording starts or lengths are an error") {
  const IdleDistances d = distances({0, 0, 0, 0, 0}, {0, 0, 0, 0, 0}, {0, 0, 0, 0, 0});
  REQUIRE_THROWS_AS(mark_idle(d, {1}, IdleOptions{}), manitrack::Error);
  REQUIRE_THROWS_AS(mark_idle(d, {0, 7}, IdleOptions{}), manitrack::Error);
  REQUIRE_THROWS_AS(mark_idle(d, {0, 3, 2}, IdleOptions{}), manitrack::Error);
  const IdleDistances short_last = distances({0, 0, 0}, {0, 0}, {0, 0, 0});
  REQUIRE_THROWS_AS(mark_idle(short_last, {0}, IdleOptions{}), manitrack::Error);
}
