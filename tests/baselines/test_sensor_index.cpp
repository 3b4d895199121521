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
  CHECK(index.trees_built() > 1);   // dropout patterns got their own trees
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
