#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "manitrack/baselines/sensor_index.hpp"
#include "manitrack/sdk/error.hpp"

using manitrack::baselines::SensorIndex;

namespace {

// Brute force over the present coordinates: the definition the index must match.
std::pair<Eigen::Index, double> brute_force(const SensorIndex::RowMatrix& points, const Eigen::VectorXd& q) {
  Eigen::Index best = -1;
  double best_d = INFINITY;
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    double d = 0;
    for (Eigen::Index c = 0; c < q.size(); ++c)
      if (!std::isnan(q[c])) d += (points(i, c) - q[c]) * (points(i, c) - q[c]);
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  return {best, best_d};
}

}  // namespace

TEST_CASE("kd-tree search is exact in 12-D, with and without missing coordinates") {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal(0.0, 30.0);
  SensorIndex::RowMatrix points(3000, 12);
  for (Eigen::Index i = 0; i < points.size(); ++i) points.data()[i] = normal(rng);
  SensorIndex index(points);
  std::uniform_int_distribution<int> coordinate(0, 11);
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::VectorXd q(12);
    for (auto& v : q) v = normal(rng);
    // Half the queries lose one or two sensors (a pitch/roll pair is two coordinates).
    if (trial % 2) q[coordinate(rng)] = std::nan("");
    if (trial % 4 == 1) q[coordinate(rng)] = std::nan("");
    double d = 0;
    const Eigen::Index found = index.nearest(q.data(), &d);
    const auto [expected, expected_d] = brute_force(points, q);
    CHECK(d == Approx(expected_d).epsilon(1e-12));
    CHECK(found == expected);
  }
  CHECK(index.trees_built() >= 1);  // recurring dropout patterns get their own trees (see below)
  CHECK(index.trees_built() <= 1 + 12 + 66);
}

TEST_CASE("a query with every value missing has no nearest row") {
  SensorIndex index(SensorIndex::RowMatrix::Random(10, 4));
  const Eigen::Vector4d q = Eigen::Vector4d::Constant(std::nan(""));
  REQUIRE(index.nearest(q.data()) == -1);
}

TEST_CASE("the index rejects non-finite training points and bad batch shapes") {
  SensorIndex::RowMatrix points = SensorIndex::RowMatrix::Random(5, 3);
  points(2, 1) = std::nan("");
  REQUIRE_THROWS_AS(SensorIndex(points), manitrack::Error);
  REQUIRE_THROWS_AS(SensorIndex(SensorIndex::RowMatrix(0, 3)), manitrack::Error);
  SensorIndex ok(SensorIndex::RowMatrix::Random(5, 3));
  REQUIRE_THROWS_AS(ok.nearest(SensorIndex::RowMatrix::Random(2, 4)), manitrack::Error);
  REQUIRE(ok.nearest(ok.points()) == Eigen::VectorXi::LinSpaced(5, 0, 4));
}

TEST_CASE("dropout patterns: scanned until they recur, trees bounded, answers exact either way") {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal(0.0, 30.0);
  // 20,000 rows of 36 values: 5.8 MB a projected copy, so the cache holds 46 partial trees.
  SensorIndex::RowMatrix points(20000, 36);
  for (Eigen::Index i = 0; i < points.size(); ++i) points.data()[i] = normal(rng);
  SensorIndex index(points);
  // One pattern asked for repeatedly: a tree after kBuildAfter queries, exact before and after.
  Eigen::VectorXd q(36);
  for (int trial = 0; trial < 2 * SensorIndex::kBuildAfter; ++trial) {
    for (auto& v : q) v = normal(rng);
    q[3] = std::nan("");
    double d = 0;
    const Eigen::Index found = index.nearest(q.data(), &d);
    const auto [expected, expected_d] = brute_force(points, q);
    CHECK(found == expected);
    CHECK(d == Approx(expected_d).epsilon(1e-12));
    CHECK(index.trees_built() == (trial + 1 >= SensorIndex::kBuildAfter ? 2u : 1u));
  }
  // Many recurring patterns (each 36-D mask asked kBuildAfter times): the cache holds at most
  // max(4, kCacheBytes / (N d 8)) partial trees however many were built.
  std::uniform_int_distribution<int> coordinate(0, 35);
  for (int pattern = 0; pattern < 120; ++pattern) {
    const int a = coordinate(rng), b = coordinate(rng);
    for (int r = 0; r < SensorIndex::kBuildAfter; ++r) {
      for (auto& v : q) v = normal(rng);
      q[a] = std::nan("");
      q[b] = std::nan("");
      Eigen::Index rows[5];
      double d2[5];
      REQUIRE(index.nearest_k(q.data(), 5, rows, d2) == 5);
      CHECK(rows[0] == brute_force(points, q).first);
      for (int i = 1; i < 5; ++i) CHECK(d2[i] >= d2[i - 1]);
    }
  }
  const std::size_t cap = std::max<std::size_t>(4, SensorIndex::kCacheBytes / (20000 * 36 * sizeof(double)));
  REQUIRE(cap == 46);
  CHECK(index.trees_built() > cap + 1);  // more were built than are held
  CHECK(index.trees_cached() <= cap + 1);
}
