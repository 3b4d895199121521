#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <set>

#include "manitrack/sdk/error.hpp"
#include "manitrack/sdk/parameters.hpp"
#include "rbf_regression/rbf_regression.hpp"
#include "regression_support.hpp"

using manitrack::Error;
using manitrack::StateArchive;
using manitrack::plugins::RbfRegression;
namespace mt = manitrack::test;

namespace {

RbfRegression make_rbf(std::map<std::string, std::string> overrides = {}) {
  auto values = mt::defaults_of(RbfRegression::parameters());
  for (auto& [k, v] : overrides) values[k] = v;
  return RbfRegression(manitrack::resolve_parameters(RbfRegression::parameters(), values, "[test]"));
}

std::string str(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

// Runs rbf_oracle.py at the plugin's width and ridge and returns its predictions at Q.
Eigen::MatrixXd oracle_predictions(const RbfRegression& rbf, const Eigen::MatrixXd& X, const Eigen::MatrixXd& Z,
                                   const Eigen::MatrixXd& Q, bool all) {
  mt::TempDir tmp;
  Eigen::MatrixXd train(X.rows(), X.cols() + Z.cols());
  train << X, Z;
  mt::write_csv(tmp.file("train.csv"), train);
  mt::write_csv(tmp.file("query.csv"), Q);
  std::string centres = "all";
  if (!all) {
    centres = tmp.file("centres.csv");
    mt::write_csv(centres, Eigen::MatrixXd(rbf.centres()));
  }
  const int rc = mt::run_oracle("rbf_oracle.py", {std::to_string(X.cols()), tmp.file("train.csv"), tmp.file("query.csv"),
                                                  centres, str(rbf.width()), str(rbf.ridge()), tmp.file("out.csv")});
  REQUIRE(rc == 0);  // fails, not skips, when python3, scikit-learn or scipy is missing
  const auto rows = mt::read_csv(tmp.file("out.csv"));
  REQUIRE(rows.size() == static_cast<std::size_t>(Q.rows()));
  Eigen::MatrixXd P(Q.rows(), Z.cols());
  for (Eigen::Index i = 0; i < Q.rows(); ++i) {
    REQUIRE(rows[static_cast<std::size_t>(i)].size() == static_cast<std::size_t>(Z.cols()));
    for (Eigen::Index j = 0; j < Z.cols(); ++j) P(i, j) = rows[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
  }
  return P;
}

}  // namespace

TEST_CASE("rbf_regression declares every parameter with a valid default and a doc") {
  const auto specs = RbfRegression::parameters();
  std::set<std::string> names;
  for (const auto& s : specs) {
    INFO(s.name);
    CHECK(manitrack::check_value(s, s.default_value).empty());
    CHECK(!s.doc.empty());
    CHECK(names.insert(s.name).second);
  }
  for (const char* expected : {"centres", "n_centres", "width", "ridge", "tune", "evaluation", "seed"})
    CHECK(names.count(expected) == 1);
  CHECK(make_rbf().options().centres == RbfRegression::Centres::KMeans);
  CHECK_THROWS_WITH(make_rbf({{"ridge", "0"}}),
                    Catch::Contains("parameter 'ridge'") && Catch::Contains("expected a value in (0, ), found 0"));
  CHECK_THROWS_WITH(make_rbf({{"validation_fraction", "1"}}), Catch::Contains("validation_fraction"));
  CHECK_THROWS_WITH(make_rbf({{"n_centres", "0"}}), Catch::Contains("n_centres"));
  CHECK_THROWS_AS(make_rbf({{"centres", "some"}}), Error);
}

TEST_CASE("rbf_regression at fixed width/ridge matches scikit-learn KernelRidge and a least-squares oracle") {
  const auto data = mt::noisy_curve(200, 3, 0.05, 21);
  Eigen::MatrixXd X = data.X;
  X.col(1) *= 5.0;  // different units per input: standardisation must handle it
  const Eigen::MatrixXd Q = X.topRows(30).array() + 0.02;
  const double range = data.Z.maxCoeff() - data.Z.minCoeff();

  SECTION("centres = all: W = (K + lambda I)^-1 Z") {
    RbfRegression rbf = make_rbf({{"centres", "all"}, {"tune", "false"}, {"width", "0.3"}, {"ridge", "1e-3"}, {"evaluation", "exact"}});
    rbf.fit(X, data.Z);
    const Eigen::MatrixXd ours = rbf.predict(Q), theirs = oracle_predictions(rbf, X, data.Z, Q, true);
    const double err = (ours - theirs).cwiseAbs().maxCoeff() / range;
    INFO("max |ours - sklearn| / range = " << err);
    CHECK(err < 1e-6);
  }
  SECTION("centres = kmeans: subset-of-regressors ridge") {
    RbfRegression rbf = make_rbf({{"n_centres", "40"}, {"tune", "false"}, {"width", "0.4"}, {"ridge", "1e-4"}, {"evaluation", "exact"}});
    rbf.fit(X, data.Z);
    CHECK(rbf.centres().rows() == 40);
    const Eigen::MatrixXd ours = rbf.predict(Q), theirs = oracle_predictions(rbf, X, data.Z, Q, false);
    const double err = (ours - theirs).cwiseAbs().maxCoeff() / range;
    INFO("max |ours - lstsq| / range = " << err);
    CHECK(err < 1e-6);
  }
}

TEST_CASE("rbf_regression tuning lowers the held-out error and generalises") {
  const auto data = mt::noisy_curve(1200, 6, 0.03, 5);
  const auto test = mt::noisy_curve(300, 6, 0.03, 6);
  RbfRegression tuned = make_rbf({{"n_centres", "120"}});
  tuned.fit(data.X, data.Z);
  const auto& s = tuned.fit_summary();
  CHECK(s.evaluations > 0);
  CHECK(s.evaluations <= 100);
  CHECK(s.width > 0);
  // The start (sigma_0, lambda = 1e-3) evaluated on the same split is no better.
  RbfRegression start = make_rbf({{"n_centres", "120"}, {"tune", "false"}, {"width", str(s.start_width)},
                                  {"ridge", "1e-3"}});
  start.fit(data.X, data.Z);
  const auto rmse = [&](const RbfRegression& m) {
    return std::sqrt((m.predict(test.X) - test.Z).array().square().mean());
  };
  INFO("tuned width " << s.width << " ridge " << s.ridge << " held-out MSE " << s.validation_error);
  CHECK(rmse(tuned) <= rmse(start) * 1.02);
  // Target noise is 0.05 per output; a good fit is not far above it.
  CHECK(rmse(tuned) < 0.12);
}

TEST_CASE("rbf_regression grid evaluation stays close to the exact sum") {
  const auto data = mt::noisy_curve(1000, 8, 0.03, 8);
  const double range = data.Z.maxCoeff() - data.Z.minCoeff();
  RbfRegression exact = make_rbf({{"n_centres", "100"}, {"evaluation", "exact"}});
  exact.fit(data.X, data.Z);
  StateArchive archive;
  exact.save(archive);
  RbfRegression grid = make_rbf({{"evaluation", "grid"}});
  grid.load(archive);
  CHECK(grid.fit_summary().grid_nodes > 0);
  Eigen::MatrixXd Q = data.X.topRows(200).array() + 0.01;
  Q.row(0) << 10.0, -10.0;  // outside the grid: exact fallback, reverts to the target mean
  const Eigen::MatrixXd a = exact.predict(Q), b = grid.predict(Q);
  const double err = (a - b).cwiseAbs().maxCoeff() / range;
  INFO("max grid error / range = " << err);
  CHECK(err < 5e-3);
  CHECK((a.row(0) - data.Z.colwise().mean()).cwiseAbs().maxCoeff() < 1e-9);
  CHECK((a.row(0).array() == b.row(0).array()).all());
}

TEST_CASE("rbf_regression save/load gives bit-identical predictions") {
  const auto data = mt::noisy_curve(400, 4, 0.03, 9);
  const Eigen::MatrixXd Q = data.X.topRows(64).array() - 0.015;
  for (const char* centres : {"kmeans", "random", "all"})
    for (const char* eval : {"auto", "exact", "grid"}) {
      INFO(centres << " / " << eval);
      RbfRegression rbf = make_rbf({{"centres", centres}, {"n_centres", "50"}, {"evaluation", eval},
                                    {"max_evaluations", "25"}});
      rbf.fit(data.X, data.Z);
      StateArchive archive;
      rbf.save(archive);
      CHECK(archive.plugin == "rbf_regression");
      RbfRegression loaded = make_rbf({{"evaluation", eval}});
      loaded.load(archive);
      const Eigen::MatrixXd a = rbf.predict(Q), b = loaded.predict(Q);
      CHECK((a.array() == b.array()).all());
      CHECK(loaded.input_dim() == 2);
      CHECK(loaded.output_dim() == 4);
    }
  StateArchive other;
  other.plugin = "nadaraya_watson";
  other.state_version = RbfRegression::kStateVersion;
  RbfRegression rbf = make_rbf();
  CHECK_THROWS_AS(rbf.load(other), Error);
}

TEST_CASE("rbf_regression bad fits and bad queries are clear errors") {
  const auto data = mt::noisy_curve(60, 2, 0.03, 10);
  RbfRegression rbf = make_rbf({{"n_centres", "20"}, {"max_evaluations", "10"}});
  Eigen::MatrixXd out(2, 2);
  CHECK_THROWS_WITH(rbf.predict(data.X.topRows(2), out), Catch::Contains("before fit"));
  CHECK_THROWS_WITH(rbf.fit(data.X, data.Z.topRows(59)), Catch::Contains("59"));
  CHECK_THROWS_WITH(rbf.fit(data.X.topRows(4), data.Z.topRows(4)), Catch::Contains("at least 5"));
  CHECK_THROWS_WITH(make_rbf({{"n_centres", "100"}}).fit(data.X, data.Z), Catch::Contains("n_centres = 100 exceeds"));
  Eigen::MatrixXd bad = data.X;
  bad(11, 0) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH(rbf.fit(bad, data.Z), Catch::Contains("row 11, column 0"));
  Eigen::MatrixXd constant = data.X;
  constant.col(1).setConstant(2.0);
  CHECK_THROWS_WITH(rbf.fit(constant, data.Z), Catch::Contains("column 1 is constant"));
  Eigen::MatrixXd dup = data.X;
  dup.row(30) = dup.row(3);
  CHECK_THROWS_WITH(make_rbf({{"centres", "all"}}).fit(dup, data.Z), Catch::Contains("rows 3 and 30 are identical"));
  CHECK_NOTHROW(rbf.fit(dup, data.Z));  // k-means centres are distinct regardless
  CHECK_THROWS_WITH(make_rbf({{"evaluation", "grid"}}).fit(Eigen::MatrixXd::Random(30, 4), Eigen::MatrixXd::Random(30, 1)),
                    Catch::Contains("input dimension <= 3"));

  rbf.fit(data.X, data.Z);
  CHECK_THROWS_WITH(rbf.predict(Eigen::MatrixXd::Zero(2, 5), out), Catch::Contains("5 columns"));
  Eigen::MatrixXd wrong(2, 3);
  CHECK_THROWS_WITH(rbf.predict(data.X.topRows(2), wrong), Catch::Contains("expected 2 x 2"));
  Eigen::MatrixXd q = data.X.topRows(2);
  q(0, 1) = -std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH(rbf.predict(q, out), Catch::Contains("queries must be finite"));
}

TEST_CASE("rbf_regression handles 12-D inputs") {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Index n = 1500;
  Eigen::MatrixXd latent(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) latent.row(i) << normal(rng), normal(rng);
  const Eigen::MatrixXd A = Eigen::MatrixXd::Random(2, 12), B = Eigen::MatrixXd::Random(2, 10);
  const Eigen::MatrixXd X = (latent * A).array().sin(), Z = (latent * B).array().cos();
  RbfRegression rbf = make_rbf({{"n_centres", "150"}, {"max_evaluations", "40"}});
  rbf.fit(X.topRows(1200), Z.topRows(1200));
  const Eigen::MatrixXd pred = rbf.predict(X.bottomRows(300));
  const double rmse = std::sqrt((pred - Z.bottomRows(300)).array().square().mean());
  const Eigen::MatrixXd Zt = Z.bottomRows(300);
  const double sd = std::sqrt((Zt.rowwise() - Zt.colwise().mean()).array().square().mean());
  INFO("held-out RMSE " << rmse << " vs target sd " << sd);
  CHECK(rmse < 0.3 * sd);
}
