#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "manitrack/data/self_calibration.hpp"
#include "manitrack/sdk/error.hpp"

using manitrack::data::SelfCalibration;
using manitrack::data::SelfCalibrationOptions;

// The forgetting mean, written out term by term over the frames where the column has a residual
// (a missing frame neither adds nor ages): with i(k) the count of such frames before k,
// b_t = Σ_k λ^(i(t)-1-i(k)) r_k / (Σ_k λ^(i(t)-1-i(k)) + P) over k < t: what apply() removes
// from frame t.
static double brute(const Eigen::MatrixXd& r, Eigen::Index t, Eigen::Index j, const SelfCalibrationOptions& o) {
  const double lambda = std::exp2(-1.0 / o.halflife);
  std::vector<Eigen::Index> seen;  // i(k) = its position here
  for (Eigen::Index k = 0; k < r.rows(); ++k)
    if (std::isfinite(r(k, j))) seen.push_back(k);
  const auto i = [&](Eigen::Index k) {
    return static_cast<double>(std::lower_bound(seen.begin(), seen.end(), k) - seen.begin());
  };
  double s = 0, w = 0;
  for (const Eigen::Index k : seen) {
    if (k >= t) continue;
    const double f = std::pow(lambda, i(t) - 1 - i(k));
    s += f * std::clamp(r(k, j), -o.clip, o.clip);
    w += f;
  }
  return w + o.prior > 0 ? s / (w + o.prior) : 0.0;
}

TEST_CASE("SelfCalibration: the forgetting mean is the formula's, term by term") {
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 8);
  Eigen::MatrixXd raw(60, 3), reference(60, 3);
  for (Eigen::Index t = 0; t < 60; ++t)
    for (Eigen::Index j = 0; j < 3; ++j) {
      reference(t, j) = noise(rng);
      raw(t, j) = reference(t, j) + 3.0 * static_cast<double>(j) - 2 + noise(rng) * 0.5;
    }
  raw(10, 1) = std::nan("");  // a missing value: no residual that frame, its column only waits
  raw(31, 2) = 40;            // an outlier: clipped
  const SelfCalibrationOptions o{7.0, 3.0, 6.0};
  const Eigen::MatrixXd residual = raw - reference;
  SelfCalibration c(3, o);
  Eigen::VectorXd applied(3);
  for (Eigen::Index t = 0; t < 60; ++t) {
    c.apply(raw.row(t).transpose(), applied);
    for (Eigen::Index j = 0; j < 3; ++j) {
      CHECK(c.offsets()[j] == Approx(brute(residual, t, j, o)).margin(1e-12));
      if (std::isfinite(raw(t, j))) CHECK(applied[j] == Approx(raw(t, j) - c.offsets()[j]).margin(1e-12));
    }
    CHECK(std::isnan(t == 10 ? applied[1] : std::nan("")));  // missing stays missing
    c.update(raw.row(t).transpose(), reference.row(t).transpose());
  }
  c.reset();
  CHECK(c.offsets().isZero(0));
  // No prior and nothing seen: zero, not 0/0.
  CHECK(SelfCalibration(2, {5.0, 0.0, 1.0}).offsets().isZero(0));
  CHECK_THROWS_WITH(SelfCalibration(2, {0.0, 1.0, 1.0}), Catch::Contains("half-life"));
  CHECK_THROWS_WITH(SelfCalibration(2, {1.0, -1.0, 1.0}), Catch::Contains("prior"));
  CHECK_THROWS_WITH(SelfCalibration(2, {1.0, 1.0, 0.0}), Catch::Contains("clip"));
}
