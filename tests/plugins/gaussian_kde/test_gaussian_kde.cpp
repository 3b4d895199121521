#include <cstdio>

#include <catch2/catch.hpp>

#include "density_data.hpp"
#include "gaussian_kde/gaussian_kde.hpp"
#include "manitrack/sdk/error.hpp"

using manitrack::Error;
using manitrack::plugins::GaussianKde;
using test_support::params;

namespace {

// Queries: some training points jittered, some between, some far outside the data.
Eigen::MatrixXd queries(const Eigen::MatrixXd& X, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd Q(60, X.cols());
  for (Eigen::Index i = 0; i < 60; ++i)
    for (Eigen::Index c = 0; c < X.cols(); ++c) Q(i, c) = (i < 40 ? X(i * 5, c) : 0.0) + (i < 50 ? 0.3 : 3.0) * g(rng);
  Q.row(59).setConstant(12.0);  // far in the tail: needs log space
  return Q;
}

Eigen::VectorXd scipy_logpdf(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Q, double factor,
                             const std::string& covariance) {
  const auto px = test_support::temp_path("kde_points.txt"), pq = test_support::temp_path("kde_queries.txt"),
             po = test_support::temp_path("kde_out.txt");
  density_data::write_matrix(px, X);
  density_data::write_matrix(pq, Q);
  char f[64];
  std::snprintf(f, sizeof f, "%.17g", factor);
  // Fails (not skips) when /usr/bin/python3 or scipy is missing.
  REQUIRE(test_support::run_oracle("kde_oracle.py", "logpdf " + px.string() + " " + pq.string() + " " + f + " " +
                                                        covariance + " " + po.string()) == 0);
  const Eigen::MatrixXd out = test_support::read_matrix(po, 1);
  std::remove(px.c_str());
  std::remove(pq.c_str());
  std::remove(po.c_str());
  REQUIRE(out.rows() == Q.rows());
  return out.col(0);
}

double max_relative_error(const Eigen::VectorXd& a, const Eigen::VectorXd& ref) {
  return ((a - ref).array().abs() / ref.array().abs().max(1e-300)).maxCoeff();
}

}  // namespace

TEST_CASE("gaussian_kde declares every parameter with a valid default and a doc") {
  for (const auto& spec : GaussianKde::parameters()) {
    INFO(spec.name);
    CHECK(manitrack::check_value(spec, spec.default_value).empty());
    CHECK(!spec.doc.empty());
  }
  GaussianKde kde(params<GaussianKde>());
  CHECK_THROWS_WITH(kde.dim(), Catch::Contains("before fit"));
}

TEST_CASE("gaussian_kde log density agrees with scipy.stats.gaussian_kde on the same bandwidth") {
  const Eigen::MatrixXd X = density_data::ring(300, 1);
  const Eigen::MatrixXd Q = queries(X, 2);
  for (const char* rule : {"scott", "silverman"}) {
    for (const char* cov : {"full", "diagonal"}) {
      GaussianKde kde(params<GaussianKde>({{"rule", rule}, {"covariance", cov}, {"scale", "0.7"},
                                           {"evaluation", "exact"}}));
      kde.fit(X);
      const Eigen::VectorXd ours = kde.log_density(Q);
      const Eigen::VectorXd ref = scipy_logpdf(X, Q, kde.factor() * 0.7, cov);
      const double err = max_relative_error(ours, ref);
      INFO("rule " << rule << ", covariance " << cov << ": max relative error vs scipy " << err
                   << ", far-tail log density " << ours[59]);
      CHECK(err < 1e-6);
      CHECK(std::isfinite(ours[59]));
      CHECK(ours[59] < -100);
      // The truncated sum is the same to rounding.
      Eigen::VectorXd truncated(Q.rows());
      kde.log_density_truncated(Q, truncated);
      CHECK((truncated - ours).cwiseAbs().maxCoeff() < 1e-9);
    }
  }
  // 3-D, exact evaluation: the general-dimension path.
  Eigen::MatrixXd X3(300, 3);
  X3.leftCols(2) = X;
  X3.col(2) = X.col(0).array().square() * 0.3 + X.col(1).array() * 0.2 + 0.1 * density_data::ring(300, 9).col(0).array();
  GaussianKde kde3(params<GaussianKde>({{"evaluation", "exact"}}));
  kde3.fit(X3);
  const Eigen::MatrixXd Q3 = queries(X3, 3);
  const double err3 = max_relative_error(kde3.log_density(Q3), scipy_logpdf(X3, Q3, kde3.factor(), "full"));
  INFO("3-D: max relative error vs scipy " << err3);
  CHECK(err3 < 1e-6);
}

TEST_CASE("gaussian_kde evaluation = auto uses a 3-D grid that agrees with scipy within its interpolation error") {
  // A curved 3-D sheet, like a 3-D Laplacian Eigenmaps embedding.
  const Eigen::MatrixXd ring = density_data::ring(3000, 11);
  Eigen::MatrixXd X(3000, 3);
  X.leftCols(2) = ring;
  X.col(2) = ring.col(0).array().square() * 0.3 + 0.2 * density_data::ring(3000, 12).col(1).array();
  GaussianKde kde(params<GaussianKde>());  // evaluation = auto
  kde.fit(X);
  CHECK(kde.evaluation_for(3) == GaussianKde::Evaluation::Grid);
  CHECK(kde.evaluation_for(2) == GaussianKde::Evaluation::Grid);
  CHECK(kde.evaluation_for(4) == GaussianKde::Evaluation::Truncated);
  CHECK(kde.grid_nodes() > 10000);
  CHECK_THAT(kde.fit_report(), Catch::Contains("evaluation auto (grid)"));
  // Where the tracker puts particles (samples of the prior) and a few far queries.
  std::mt19937_64 rng(8);
  Eigen::MatrixXd Q(500, 3);
  kde.sample(rng, Q.topRows(480));
  Q.bottomRows(20) = queries(X, 4).bottomRows(20);
  const Eigen::VectorXd ours = kde.log_density(Q);
  const Eigen::VectorXd ref = scipy_logpdf(X, Q, kde.factor(), "full");
  const Eigen::ArrayXd err = (ours - ref).array().abs();
  INFO("3-D grid: " << kde.grid_nodes() << " nodes, max abs error of the log density on prior samples "
                    << err.head(480).maxCoeff() << " (mean " << err.head(480).mean() << "), on far queries "
                    << err.tail(20).maxCoeff());
  CHECK(err.head(480).maxCoeff() < 0.03);
  CHECK(err.head(480).mean() < 0.01);  // measured 0.0073 (648,960 nodes)
  // Outside the grid: the truncated sum, equal to scipy to rounding.
  for (Eigen::Index i = 480; i < 500; ++i) CHECK(std::abs(ours[i] - ref[i]) < 1e-6 * std::abs(ref[i]) + 0.03);
  // 4-D: auto falls back to the truncated sum.
  Eigen::MatrixXd X4(400, 4);
  X4.leftCols(3) = X.topRows(400);
  X4.col(3) = density_data::ring(400, 13).col(0);
  GaussianKde kde4(params<GaussianKde>());
  kde4.fit(X4);
  CHECK(kde4.grid_nodes() == 0);
  const Eigen::MatrixXd Q4 = queries(X4, 5);
  CHECK(max_relative_error(kde4.log_density(Q4), scipy_logpdf(X4, Q4, kde4.factor(), "full")) < 1e-6);
}

TEST_CASE("gaussian_kde leave-one-out factor matches an independent scipy optimisation") {
  const Eigen::MatrixXd X = density_data::ring(250, 4);
  GaussianKde kde(params<GaussianKde>({{"rule", "loo"}, {"loo_max_points", "250"}, {"evaluation", "exact"}}));
  kde.fit(X);
  const auto px = test_support::temp_path("kde_loo_points.txt"), po = test_support::temp_path("kde_loo_out.txt");
  density_data::write_matrix(px, X);
  const double scott = std::pow(250.0, -1.0 / 6.0);
  char s[64];
  std::snprintf(s, sizeof s, "%.17g", scott);
  REQUIRE(test_support::run_oracle("kde_oracle.py", "loo " + px.string() + " " + s + " " + po.string()) == 0);
  const double ref = test_support::read_matrix(po, 1)(0, 0);
  std::remove(px.c_str());
  std::remove(po.c_str());
  INFO("LOO factor " << kde.factor() << ", scipy " << ref << ", Scott " << scott << "; " << kde.fit_report());
  CHECK(kde.factor() == Approx(ref).epsilon(1e-3));
  CHECK(kde.factor() < scott);  // a ring is far from Gaussian: LOO wants a narrower kernel
}

TEST_CASE("gaussian_kde grid evaluation is close to the exact sum and falls back outside the grid") {
  const Eigen::MatrixXd X = density_data::ring(5000, 5);
  GaussianKde grid(params<GaussianKde>({{"evaluation", "grid"}}));
  grid.fit(X);
  GaussianKde exact(params<GaussianKde>({{"evaluation", "exact"}}));
  exact.fit(X);
  // Queries where the tracker puts particles: samples of the prior itself, plus uniform
  // points over the bounding box.
  std::mt19937_64 rng(7);
  Eigen::MatrixXd Q(600, 2);
  grid.sample(rng, Q.topRows(400));
  std::uniform_real_distribution<double> u(-2.5, 2.5);
  for (Eigen::Index i = 400; i < 600; ++i) Q.row(i) << u(rng), u(rng);
  const Eigen::VectorXd e = exact.log_density(Q);
  const Eigen::VectorXd g = grid.log_density(Q);
  const Eigen::ArrayXd err = (g - e).array().abs();
  INFO("grid nodes " << grid.grid_nodes() << ": max abs error " << err.maxCoeff() << ", mean on prior samples "
                     << err.head(400).mean() << ", mean on uniform queries " << err.tail(200).mean());
  CHECK(err.head(400).maxCoeff() < 0.02);
  CHECK(err.maxCoeff() < 0.1);
  CHECK(grid.grid_nodes() > 1000);

  // Far outside the grid: the truncated exact sum, not an extrapolation.
  Eigen::MatrixXd far(2, 2);
  far << 30.0, -40.0, std::numeric_limits<double>::infinity(), 0.0;
  const Eigen::VectorXd gf = grid.log_density(far);
  CHECK(gf[0] == Approx(exact.log_density(far.topRows(1))[0]).epsilon(1e-12));
  CHECK(gf[1] == -std::numeric_limits<double>::infinity());
}

TEST_CASE("gaussian_kde samples come from the mixture and are reproducible for a seed") {
  const Eigen::MatrixXd X = density_data::ring(2000, 6);
  GaussianKde kde(params<GaussianKde>());
  kde.fit(X);
  manitrack::Rng a(42), b(42);
  Eigen::MatrixXd S1(40000, 2), S2(40000, 2);
  kde.sample(a, S1);
  kde.sample(b, S2);
  CHECK(S1 == S2);
  // Mixture covariance = population covariance of the centres + H.
  const Eigen::MatrixXd Xc = X.rowwise() - X.colwise().mean();
  const Eigen::MatrixXd expected = Xc.transpose() * Xc / 2000.0 + kde.kernel_covariance();
  const Eigen::MatrixXd Sc = S1.rowwise() - S1.colwise().mean();
  const Eigen::MatrixXd got = Sc.transpose() * Sc / 40000.0;
  CHECK((got - expected).cwiseAbs().maxCoeff() < 0.03 * expected.cwiseAbs().maxCoeff());
  CHECK((S1.colwise().mean() - X.colwise().mean()).cwiseAbs().maxCoeff() < 0.02);
}

TEST_CASE("gaussian_kde save/load round trip gives bit-identical densities and samples") {
  const Eigen::MatrixXd X = density_data::ring(800, 7);
  for (const char* evaluation : {"exact", "truncated", "grid"}) {
    GaussianKde kde(params<GaussianKde>({{"evaluation", evaluation}, {"rule", "silverman"}}));
    kde.fit(X);
    manitrack::StateArchive ar;
    kde.save(ar);
    GaussianKde loaded(params<GaussianKde>({{"evaluation", evaluation}}));
    loaded.load(ar);
    const Eigen::MatrixXd Q = queries(X, 8);
    INFO(evaluation);
    CHECK(loaded.log_density(Q) == kde.log_density(Q));
    manitrack::Rng a(1), b(1);
    Eigen::MatrixXd s1(50, 2), s2(50, 2);
    kde.sample(a, s1);
    loaded.sample(b, s2);
    CHECK(s1 == s2);
    CHECK(loaded.fit_report() == kde.fit_report());
  }
  manitrack::StateArchive wrong;
  wrong.plugin = "random_walk";
  wrong.state_version = 1;
  GaussianKde kde(params<GaussianKde>());
  CHECK_THROWS_WITH(kde.load(wrong), Catch::Contains("random_walk"));
}

TEST_CASE("gaussian_kde rejects bad parameters and bad data with clear errors") {
  CHECK_THROWS_WITH(GaussianKde(params<GaussianKde>({{"scale", "0"}})), Catch::Contains("'scale'"));
  CHECK_THROWS_WITH(GaussianKde(params<GaussianKde>({{"grid_resolution", "-1"}})), Catch::Contains("grid_resolution"));
  GaussianKde kde(params<GaussianKde>());
  CHECK_THROWS_WITH(kde.log_density(Eigen::MatrixXd::Zero(2, 2)), Catch::Contains("before fit"));
  CHECK_THROWS_WITH(kde.fit(Eigen::MatrixXd::Zero(2, 2)), Catch::Contains("more points than dimensions"));
  Eigen::MatrixXd X = density_data::ring(100, 1);
  X(10, 1) = std::nan("");
  CHECK_THROWS_WITH(kde.fit(X), Catch::Contains("row 10, column 1"));
  Eigen::MatrixXd line(50, 2);
  line.col(0) = Eigen::VectorXd::LinSpaced(50, 0, 1);
  line.col(1) = 2 * line.col(0);
  CHECK_THROWS_WITH(kde.fit(line), Catch::Contains("singular"));
  GaussianKde grid4(params<GaussianKde>({{"evaluation", "grid"}}));
  CHECK_THROWS_WITH(grid4.fit(Eigen::MatrixXd::Random(50, 4)), Catch::Contains("evaluation = truncated"));

  GaussianKde loo(params<GaussianKde>({{"rule", "loo"}}));
  Eigen::MatrixXd dup = density_data::ring(100, 2);
  dup.row(70) = dup.row(20);
  CHECK_THROWS_WITH(loo.fit(dup), Catch::Contains("rows 20 and 70 are identical"));

  kde.fit(density_data::ring(100, 1));
  Eigen::VectorXd out2(2);
  CHECK_THROWS_WITH(kde.log_density(Eigen::MatrixXd::Zero(2, 3), out2), Catch::Contains("dimension 2"));
  Eigen::VectorXd out3(3);
  CHECK_THROWS_WITH(kde.log_density(Eigen::MatrixXd::Zero(2, 2), out3), Catch::Contains("3 entries"));
  Eigen::MatrixXd q = Eigen::MatrixXd::Zero(2, 2);
  q(1, 0) = std::nan("");
  CHECK_THROWS_WITH(kde.log_density(q), Catch::Contains("row 1, column 0 is NaN"));
  manitrack::Rng rng(1);
  Eigen::MatrixXd s(3, 3);
  CHECK_THROWS_WITH(kde.sample(rng, s), Catch::Contains("columns"));

  GaussianKde tiny(params<GaussianKde>({{"grid_max_nodes", "100"}}));
  CHECK_THROWS_WITH(tiny.fit(density_data::ring(100, 1)), Catch::Contains("grid_max_nodes"));
}
