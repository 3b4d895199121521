#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "density_data.hpp"
#include "manitrack/sdk/error.hpp"
#include "motion_field/motion_field.hpp"

using manitrack::Error;
using manitrack::plugins::MotionField;
using test_support::params;

namespace {

constexpr double kOmega = 0.05;  // radians per frame: 126 frames a turn

// Recordings of points moving anticlockwise round the unit circle at kOmega per frame, each from
// another phase, with a little noise on the positions (as an embedding has).
Eigen::MatrixXd circle(std::vector<Eigen::Index>& starts, double noise = 0.005) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, noise);
  const int recordings = 8, frames = 150;
  Eigen::MatrixXd X(recordings * frames, 2);
  starts.clear();
  for (int r = 0; r < recordings; ++r) {
    starts.push_back(r * frames);
    for (int t = 0; t < frames; ++t) {
      const double a = 0.7 * r + kOmega * t;
      X.row(r * frames + t) << std::cos(a) + g(rng), std::sin(a) + g(rng);
    }
  }
  return X;
}

}  // namespace

TEST_CASE("motion_field declares every parameter with a valid default and a doc") {
  for (const auto& spec : MotionField::parameters()) {
    INFO(spec.name);
    CHECK(manitrack::check_value(spec, spec.default_value).empty());
    CHECK(!spec.doc.empty());
  }
  CHECK_THROWS_WITH(MotionField(params<MotionField>({{"gain", "-1"}})), Catch::Contains("parameter 'gain'") && Catch::Contains("expected a value in [0, ), found -1"));
  CHECK_THROWS_WITH(MotionField(params<MotionField>({{"bandwidth_scale", "0"}})), Catch::Contains("bandwidth_scale"));
}

TEST_CASE("motion_field recovers the flow round a circle") {
  std::vector<Eigen::Index> starts;
  const Eigen::MatrixXd X = circle(starts);
  MotionField field(params<MotionField>());
  field.fit(X, starts);
  // The predicted step at points of the circle: the true step is the chord to angle a + omega.
  Eigen::MatrixXd q(36, 2), truth(36, 2);
  for (int k = 0; k < 36; ++k) {
    const double a = k * M_PI / 18;
    q.row(k) << std::cos(a), std::sin(a);
    truth.row(k) << std::cos(a + kOmega) - std::cos(a), std::sin(a + kOmega) - std::sin(a);
  }
  const Eigen::MatrixXd v = field.velocity(q);
  const double step = truth.row(0).norm();  // 0.05
  double worst = 0;
  for (int k = 0; k < 36; ++k) worst = std::max(worst, (v.row(k) - truth.row(k)).norm());
  INFO("largest error of the predicted step: " << worst << " (step length " << step << ")");
  CHECK(worst < 0.1 * step);  // within 10 % of the step
  // What is left of the motion is the noise: the residual step is far smaller than the step.
  CHECK(field.noise_variance().maxCoeff() < 0.05 * step * step);

  // Propagated without noise (noise_scale tiny), a particle follows the circle: 40 frames later it
  // has turned by 40 omega = 2 rad, within 0.1 rad, and stayed on the unit circle.
  MotionField quiet(params<MotionField>({{"noise_scale", "1e-12"}}));
  quiet.fit(X, starts);
  Eigen::MatrixXd p(1, 2);
  p << 1.0, 0.0;
  manitrack::Rng rng(1);
  for (int t = 0; t < 40; ++t) quiet.propagate(rng, p);
  CHECK(std::atan2(p(0, 1), p(0, 0)) == Approx(40 * kOmega).margin(0.1));
  CHECK(p.row(0).norm() == Approx(1.0).margin(0.05));

  // gain = 0: a random walk with the residual step (no drift on average).
  MotionField still(params<MotionField>({{"gain", "0"}}));
  still.fit(X, starts);
  Eigen::MatrixXd many = Eigen::MatrixXd::Zero(2000, 2);
  many.col(0).setOnes();
  still.propagate(rng, many);
  CHECK(std::abs(many.col(1).mean()) < 0.01 * step + 3 * std::sqrt(still.noise_variance()[1] / 2000));
}

TEST_CASE("motion_field: deterministic for a seed, save/load bit-identical, bad input refused") {
  std::vector<Eigen::Index> starts;
  const Eigen::MatrixXd X = circle(starts, 0.02);
  MotionField field(params<MotionField>());
  field.fit(X, starts);
  manitrack::StateArchive a;
  field.save(a);
  MotionField loaded(params<MotionField>());
  loaded.load(a);
  Eigen::MatrixXd p1 = X.topRows(50), p2 = X.topRows(50);
  manitrack::Rng r1(7), r2(7);
  field.propagate(r1, p1);
  loaded.propagate(r2, p2);
  CHECK(p1 == p2);
  Eigen::MatrixXd three = Eigen::MatrixXd::Zero(2, 3);
  CHECK_THROWS_WITH(field.propagate(r1, three), Catch::Contains("dimension 2"));
  MotionField fresh(params<MotionField>());
  CHECK_THROWS_WITH(fresh.dim(), Catch::Contains("before fit"));
  CHECK_THROWS_WITH(fresh.fit(X, {5}), Catch::Contains("begin with row 0"));
  Eigen::MatrixXd bad = X;
  bad(3, 1) = std::nan("");
  CHECK_THROWS_WITH(fresh.fit(bad, starts), Catch::Contains("finite"));
  a.put("steps", Eigen::MatrixXd(Eigen::MatrixXd::Zero(2, 2)));
  CHECK_THROWS_WITH(fresh.load(a), Catch::Contains("corrupt"));
}
