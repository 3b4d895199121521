#include <catch2/catch.hpp>

#include "density_data.hpp"
#include "manitrack/sdk/error.hpp"
#include "random_walk/random_walk.hpp"

using manitrack::Error;
using manitrack::plugins::RandomWalk;
using test_support::params;

namespace {

// Two recordings of a slow 2-D loop; the second starts far from where the first ends,
// so a step across the boundary would inflate the consecutive variance.
Eigen::MatrixXd two_recordings() {
  Eigen::MatrixXd X(400, 2);
  for (Eigen::Index i = 0; i < 200; ++i) X.row(i) << std::cos(0.01 * i), 0.5 * std::sin(0.02 * i);
  for (Eigen::Index i = 0; i < 200; ++i) X.row(200 + i) << 10.0 + 0.002 * i, -0.003 * i;
  return X;
}

}  // namespace

TEST_CASE("random_walk declares every parameter with a valid default and a doc") {
  for (const auto& spec : RandomWalk::parameters()) {
    INFO(spec.name);
    CHECK(manitrack::check_value(spec, spec.default_value).empty());
    CHECK(!spec.doc.empty());
  }
}

TEST_CASE("random_walk consecutive covariance is the mean squared step within recordings") {
  const Eigen::MatrixXd X = two_recordings();
  RandomWalk walk(params<RandomWalk>({{"scale", "2"}}));
  walk.fit(X, {0, 200});
  Eigen::Vector2d expected = Eigen::Vector2d::Zero();
  for (Eigen::Index i = 0; i + 1 < 400; ++i)
    if (i != 199) expected += (X.row(i + 1) - X.row(i)).cwiseAbs2().transpose();
  expected /= 398.0;
  CHECK((walk.step_variance() - 2.0 * expected).cwiseAbs().maxCoeff() < 1e-15);
  CHECK(walk.step_variance()[0] < 1e-3);  // the boundary jump (~10) is not a step
  CHECK(walk.dim() == 2);
}

TEST_CASE("random_walk latent covariance is the variance of the whole embedding (the paper)") {
  const Eigen::MatrixXd X = two_recordings();
  RandomWalk walk(params<RandomWalk>({{"covariance", "latent"}}));
  walk.fit(X, {0, 200});
  const Eigen::MatrixXd Xc = X.rowwise() - X.colwise().mean();
  const Eigen::VectorXd var = Xc.colwise().squaredNorm().transpose() / 399.0;
  CHECK((walk.step_variance() - var).cwiseAbs().maxCoeff() < 1e-12);
}

TEST_CASE("random_walk propagates a batch with the fitted step distribution, reproducibly") {
  RandomWalk walk(params<RandomWalk>({{"covariance", "latent"}}));
  walk.fit(density_data::ring(500, 1), {0});
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(50000, 2);
  P.col(0).setConstant(1.0);
  Eigen::MatrixXd P2 = P;
  manitrack::Rng a(3), b(3);
  walk.propagate(a, P);
  walk.propagate(b, P2);
  CHECK(P == P2);
  const Eigen::MatrixXd steps = P.rowwise() - Eigen::RowVector2d(1.0, 0.0);
  CHECK(std::abs(steps.col(0).mean()) < 0.02);
  for (Eigen::Index c = 0; c < 2; ++c)
    CHECK(steps.col(c).squaredNorm() / 50000.0 == Approx(walk.step_variance()[c]).epsilon(0.03));
  CHECK(std::abs(steps.col(0).dot(steps.col(1))) / 50000.0 < 0.02);  // independent axes
}

TEST_CASE("random_walk save/load round trip gives bit-identical propagation") {
  RandomWalk walk(params<RandomWalk>());
  walk.fit(two_recordings(), {0, 200});
  manitrack::StateArchive ar;
  walk.save(ar);
  RandomWalk loaded(params<RandomWalk>());
  loaded.load(ar);
  Eigen::MatrixXd p1 = Eigen::MatrixXd::Ones(100, 2), p2 = p1;
  manitrack::Rng a(9), b(9);
  walk.propagate(a, p1);
  loaded.propagate(b, p2);
  CHECK(p1 == p2);
  ar.state_version = 2;
  CHECK_THROWS_WITH(loaded.load(ar), Catch::Contains("format version 2"));
}

TEST_CASE("random_walk rejects bad parameters and bad data with clear errors") {
  CHECK_THROWS_WITH(RandomWalk(params<RandomWalk>({{"scale", "-1"}})), Catch::Contains("'scale'"));
  RandomWalk walk(params<RandomWalk>());
  manitrack::Rng rng(1);
  Eigen::MatrixXd p = Eigen::MatrixXd::Zero(3, 2);
  CHECK_THROWS_WITH(walk.propagate(rng, p), Catch::Contains("before fit"));
  CHECK_THROWS_WITH(walk.fit(Eigen::MatrixXd::Zero(1, 2), {0}), Catch::Contains("at least 2"));
  CHECK_THROWS_WITH(walk.fit(Eigen::MatrixXd::Random(3, 2), {0, 1, 2}), Catch::Contains("at least 2 frames"));
  CHECK_THROWS_WITH(walk.fit(Eigen::MatrixXd::Random(10, 2), {1}), Catch::Contains("sequence_starts"));
  Eigen::MatrixXd X = Eigen::MatrixXd::Random(10, 2);
  X(3, 1) = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH(walk.fit(X, {0}), Catch::Contains("row 3, column 1"));
  X(3, 1) = 0;
  X.col(1).setConstant(2.0);
  CHECK_THROWS_WITH(walk.fit(X, {0}), Catch::Contains("column 1 has zero"));
  walk.fit(Eigen::MatrixXd::Random(10, 2), {0});
  Eigen::MatrixXd wrong = Eigen::MatrixXd::Zero(3, 3);
  CHECK_THROWS_WITH(walk.propagate(rng, wrong), Catch::Contains("dimension 2"));
}
