#include <Eigen/SVD>
#include <catch2/catch.hpp>

#include "manitrack/sdk/error.hpp"
#include "pca/pca.hpp"
#include "embedding_support.hpp"

using manitrack::Error;
using manitrack::plugins::Pca;
using test_support::params;

namespace {

// Anisotropic Gaussian cloud in 6-D: standard deviations 5, 2, 1, 0.5, 0.2, 0.1 along a
// random orthonormal basis, shifted by an offset.
Eigen::MatrixXd cloud(Eigen::Index n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd Z(n, 6), R(6, 6);
  const double sd[6] = {5, 2, 1, 0.5, 0.2, 0.1};
  for (Eigen::Index i = 0; i < n; ++i)
    for (int d = 0; d < 6; ++d) Z(i, d) = sd[d] * g(rng);
  for (int i = 0; i < 36; ++i) R(i / 6, i % 6) = g(rng);
  const Eigen::MatrixXd Q = Eigen::HouseholderQR<Eigen::MatrixXd>(R).householderQ();
  Eigen::RowVectorXd offset(6);
  offset << 1, -2, 3, -4, 5, -6;
  return (Z * Q.transpose()).rowwise() + offset;
}

}  // namespace

TEST_CASE("pca declares every parameter with a valid default and a doc") {
  for (const auto& spec : Pca::parameters()) {
    INFO(spec.name);
    CHECK(manitrack::check_value(spec, spec.default_value).empty());
    CHECK(!spec.doc.empty());
  }
  Pca pca(params<Pca>());
  CHECK(pca.latent_dim() == 2);
  CHECK(pca.can_transform());
}

TEST_CASE("pca matches an SVD of the centred data up to the documented sign") {
  const Eigen::MatrixXd Y = cloud(500, 1);
  Pca pca(params<Pca>({{"d_x", "3"}}));
  const Eigen::MatrixXd X = pca.fit_transform(Y, {0});
  const Eigen::MatrixXd centred = Y.rowwise() - Y.colwise().mean();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(centred, Eigen::ComputeThinU | Eigen::ComputeThinV);
  for (Eigen::Index c = 0; c < 3; ++c) {
    const Eigen::VectorXd v = svd.matrixV().col(c);
    const double s = pca.components().col(c).dot(v) > 0 ? 1.0 : -1.0;
    CHECK((pca.components().col(c) - s * v).cwiseAbs().maxCoeff() < 1e-9);
    CHECK(pca.explained_variance()[c] ==
          Approx(svd.singularValues()[c] * svd.singularValues()[c] / 499.0).epsilon(1e-10));
    Eigen::Index arg = 0;
    pca.components().col(c).cwiseAbs().maxCoeff(&arg);
    CHECK(pca.components()(arg, c) > 0);
  }
  CHECK((pca.transform(Y) - X).cwiseAbs().maxCoeff() == 0.0);
  // Out-of-sample: a new point projects onto the same axes.
  const Eigen::MatrixXd q = cloud(3, 2);
  const Eigen::MatrixXd expected = (q.rowwise() - pca.mean()) * pca.components();
  CHECK((pca.transform(q) - expected).cwiseAbs().maxCoeff() < 1e-12);
}

TEST_CASE("pca whitening gives unit-variance latent columns") {
  const Eigen::MatrixXd Y = cloud(400, 3);
  Pca pca(params<Pca>({{"whiten", "true"}}));
  const Eigen::MatrixXd X = pca.fit_transform(Y, {0});
  for (Eigen::Index c = 0; c < 2; ++c) {
    CHECK(std::abs(X.col(c).mean()) < 1e-10);
    CHECK(X.col(c).squaredNorm() / 399.0 == Approx(1.0).epsilon(1e-10));
  }
  Eigen::MatrixXd flat = Y;
  flat.col(1) = flat.col(0);
  flat.rightCols(4).setZero();
  flat.col(0).setConstant(2.0);
  flat.col(1).setConstant(3.0);
  flat(0, 0) = 2.5;  // rank 1: the second component has zero variance
  CHECK_THROWS_WITH(pca.fit_transform(flat, {0}), Catch::Contains("zero variance"));
}

TEST_CASE("pca save/load round trip gives bit-identical transforms") {
  const Eigen::MatrixXd Y = cloud(300, 4);
  for (const char* whiten : {"false", "true"}) {
    Pca pca(params<Pca>({{"whiten", whiten}}));
    pca.fit_transform(Y, {0});
    manitrack::StateArchive ar;
    pca.save(ar);
    Pca loaded(params<Pca>({{"whiten", whiten}}));
    loaded.load(ar);
    const Eigen::MatrixXd q = cloud(50, 5);
    CHECK(loaded.transform(q) == pca.transform(q));
    Pca other(params<Pca>({{"whiten", std::string(whiten) == "true" ? "false" : "true"}}));
    CHECK_THROWS_WITH(other.load(ar), Catch::Contains("whiten"));
  }
}

TEST_CASE("pca rejects bad parameters and bad data with clear errors") {
  CHECK_THROWS_WITH(Pca(params<Pca>({{"d_x", "0"}})), Catch::Contains("'d_x'"));
  Pca pca(params<Pca>({{"d_x", "3"}}));
  CHECK_THROWS_WITH(pca.transform(cloud(4, 1)), Catch::Contains("before fit"));
  CHECK_THROWS_WITH(pca.fit_transform(Eigen::MatrixXd::Zero(10, 2), {0}), Catch::Contains("at least 3 dimensions"));
  CHECK_THROWS_WITH(pca.fit_transform(Eigen::MatrixXd::Zero(1, 6), {0}), Catch::Contains("at least 2 poses"));
  Eigen::MatrixXd Y = cloud(20, 1);
  Y(4, 5) = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH(pca.fit_transform(Y, {0}), Catch::Contains("row 4, column 5"));
  pca.fit_transform(cloud(20, 1), {0});
  CHECK_THROWS_WITH(pca.transform(Eigen::MatrixXd::Zero(2, 5)), Catch::Contains("6 dimensions"));
}
