#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <set>

#include "manitrack/sdk/error.hpp"
#include "manitrack/sdk/parameters.hpp"
#include "nadaraya_watson/nadaraya_watson.hpp"
#include "regression_support.hpp"

using manitrack::Error;
using manitrack::ReweightedGroupSums;
using manitrack::capability;
using manitrack::ParameterValues;
using manitrack::StateArchive;
using manitrack::plugins::NadarayaWatson;
namespace mt = manitrack::test;

namespace {

NadarayaWatson make_nw(std::map<std::string, std::string> overrides = {}) {
  auto values = mt::defaults_of(NadarayaWatson::parameters());
  for (auto& [k, v] : overrides) values[k] = v;
  return NadarayaWatson(manitrack::resolve_parameters(NadarayaWatson::parameters(), values, "[test]"));
}

// Brute-force NW at one point, straight from the formula (no shift, no truncation).
Eigen::RowVectorXd nw_formula(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Z,
                              const Eigen::VectorXd& h, const Eigen::RowVectorXd& q) {
  Eigen::RowVectorXd num = Eigen::RowVectorXd::Zero(Z.cols());
  double den = 0;
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const double u2 = ((X.row(i) - q).transpose().cwiseQuotient(h)).squaredNorm();
    const double w = std::exp(-0.5 * u2);
    num += w * Z.row(i);
    den += w;
  }
  return num / den;
}

}  // namespace

TEST_CASE("nadaraya_watson declares every parameter with a valid default and a doc") {
  const auto specs = NadarayaWatson::parameters();
  std::set<std::string> names;
  for (const auto& s : specs) {
    INFO(s.name);
    CHECK(manitrack::check_value(s, s.default_value).empty());
    CHECK(!s.doc.empty());
    CHECK(names.insert(s.name).second);
  }
  for (const char* expected : {"bandwidth_mode", "bandwidth_rule", "bandwidth", "bandwidth_scale",
                               "loo_max_points", "evaluation", "truncation_radius"})
    CHECK(names.count(expected) == 1);
  const NadarayaWatson nw = make_nw();
  CHECK(nw.options().bandwidth_rule == NadarayaWatson::BandwidthRule::Loo);
  CHECK(nw.options().evaluation == NadarayaWatson::Evaluation::Auto);
}

TEST_CASE("nadaraya_watson rejects bad parameters with the parameter's name") {
  CHECK_THROWS_WITH(make_nw({{"bandwidth_scale", "0"}}), Catch::Contains("bandwidth_scale"));
  // Caught by the declared range (SDK ABI 3) before the constructor runs.
  CHECK_THROWS_WITH(make_nw({{"bandwidth", "-1"}}),
                    Catch::Contains("parameter 'bandwidth'") && Catch::Contains("expected a value in (0, ), found -1"));
  CHECK_THROWS_WITH(make_nw({{"truncation_radius", "0"}}), Catch::Contains("truncation_radius"));
  CHECK_THROWS_WITH(make_nw({{"loo_max_points", "2"}}), Catch::Contains("loo_max_points"));
  CHECK_THROWS_WITH(make_nw({{"seed", "-3"}}), Catch::Contains("seed"));
  CHECK_THROWS_AS(make_nw({{"evaluation", "fast"}}), Error);  // not a declared choice
}

TEST_CASE("nadaraya_watson exact evaluation equals the formula and rules follow their definitions") {
  const auto data = mt::noisy_curve(300, 4, 0.05, 1);
  NadarayaWatson nw = make_nw({{"bandwidth_rule", "scott"}, {"evaluation", "exact"}});
  nw.fit(data.X, data.Z);
  // Scott's rule per dimension: sigma_d n^(-1/(d+4)).
  const Eigen::RowVectorXd mean = data.X.colwise().mean();
  for (Eigen::Index k = 0; k < 2; ++k) {
    const double sd = std::sqrt((data.X.col(k).array() - mean(k)).square().sum() / 299.0);
    CHECK(nw.bandwidth()(k) == Approx(sd * std::pow(300.0, -1.0 / 6.0)).epsilon(1e-12));
  }
  Eigen::MatrixXd q(3, 2);
  q << 0.3, 0.9, -1.0, 0.1, 0.0, 0.0;
  const Eigen::MatrixXd pred = nw.predict(q);
  for (Eigen::Index i = 0; i < q.rows(); ++i) {
    const Eigen::RowVectorXd ref = nw_formula(data.X, data.Z, nw.bandwidth(), q.row(i));
    CHECK((pred.row(i) - ref).cwiseAbs().maxCoeff() < 1e-12);
  }

  NadarayaWatson silver = make_nw({{"bandwidth_rule", "silverman"}, {"bandwidth_mode", "scalar"},
                                   {"bandwidth_scale", "2"}});
  silver.fit(data.X, data.Z);
  CHECK(silver.bandwidth()(0) == silver.bandwidth()(1));
  CHECK(silver.bandwidth()(0) == Approx(2.0 * silver.fit_summary().tuned_bandwidth(0)));

  NadarayaWatson fixed = make_nw({{"bandwidth_rule", "fixed"}, {"bandwidth", "0.125"}});
  fixed.fit(data.X, data.Z);
  CHECK(fixed.bandwidth()(0) == 0.125);
  CHECK(fixed.bandwidth()(1) == 0.125);
}

TEST_CASE("nadaraya_watson far from the data predicts the nearest training target") {
  // With the weights shifted per query nothing underflows to 0/0; the limit is the
  // nearest row (here far beyond the truncation radius, so the fallback path runs).
  Eigen::MatrixXd X(4, 1), Z(4, 2);
  X << 0, 1, 2, 3;
  Z << 0, 10, 1, 11, 2, 12, 3, 13;
  for (const char* eval : {"exact", "truncated", "grid"}) {
    INFO(eval);
    NadarayaWatson nw = make_nw({{"bandwidth_rule", "fixed"}, {"bandwidth", "0.1"}, {"evaluation", eval}});
    nw.fit(X, Z);
    Eigen::MatrixXd q(2, 1);
    q << 50.0, -40.0;
    const Eigen::MatrixXd pred = nw.predict(q);
    CHECK(pred(0, 0) == Approx(3.0));
    CHECK(pred(0, 1) == Approx(13.0));
    CHECK(pred(1, 0) == Approx(0.0).margin(1e-12));
    CHECK(pred.allFinite());
  }
}

TEST_CASE("nadaraya_watson far from a near-duplicate cluster matches the exact sum") {
  // Real Laplacian-Eigenmaps embeddings pile frames into tight clusters; far from such a
  // cluster the exact sum averages all of it, so no fixed number of nearest rows will do.
  Eigen::MatrixXd X(101, 1), Z(101, 1);
  for (Eigen::Index i = 0; i < 100; ++i) {
    X(i, 0) = 1e-7 * static_cast<double>(i);
    Z(i, 0) = static_cast<double>(i);
  }
  X(100, 0) = 1.0;
  Z(100, 0) = 1000.0;
  Eigen::MatrixXd q(2, 1);
  q << -5.0, 7.0;
  Eigen::MatrixXd ref;
  for (const char* eval : {"exact", "truncated", "grid"}) {
    INFO(eval);
    NadarayaWatson nw = make_nw({{"bandwidth_rule", "fixed"}, {"bandwidth", "0.1"}, {"evaluation", eval}});
    nw.fit(X, Z);
    const Eigen::MatrixXd pred = nw.predict(q);
    if (ref.size() == 0) {
      ref = pred;
      CHECK(ref(0, 0) == Approx(49.5).epsilon(0.01));  // the cluster's mean, not its first rows
      CHECK(ref(1, 0) == Approx(1000.0));
    }
    // Predictions search float coordinates (half the memory): 50 h from a cluster 1e-6 h wide,
    // that moves each row's weight by ~1e-4 of itself, the mean by ~1e-6 of its value.
    CHECK(std::abs(pred(0, 0) - ref(0, 0)) < (std::string(eval) == "exact" ? 1e-9 : 1e-5) * 49.5);
    CHECK(std::abs(pred(1, 0) - ref(1, 0)) < 1e-9 * 1000.0);
  }
}

TEST_CASE("nadaraya_watson LOO bandwidth agrees with statsmodels KernelReg(cv_ls)") {
  // Same data to both: 1-D and 2-D inputs, N = 150, every row in the LOO sum, exact sums.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.1);
  for (int d : {1, 2}) {
    INFO("input dimension " << d);
    const Eigen::Index n = 150;
    Eigen::MatrixXd X(n, d), Z(n, 1);
    for (Eigen::Index i = 0; i < n; ++i) {
      for (int k = 0; k < d; ++k) X(i, k) = uni(rng) * (k == 0 ? 1.0 : 2.0);
      Z(i, 0) = std::sin(2 * M_PI * X(i, 0)) + (d == 2 ? 0.5 * std::cos(1.5 * X(i, 1)) : 0.0) + noise(rng);
    }
    Eigen::MatrixXd Q(40, d);
    for (Eigen::Index i = 0; i < Q.rows(); ++i)
      for (int k = 0; k < d; ++k) Q(i, k) = (0.05 + 0.9 * uni(rng)) * (k == 0 ? 1.0 : 2.0);

    mt::TempDir tmp;
    Eigen::MatrixXd train(n, d + 1);
    train << X, Z;
    mt::write_csv(tmp.file("train.csv"), train);
    mt::write_csv(tmp.file("query.csv"), Q);
    const int rc = mt::run_oracle("nw_oracle.py", {tmp.file("train.csv"), tmp.file("query.csv"), tmp.file("out.csv")});
    REQUIRE(rc == 0);  // fails, not skips, when python3 or statsmodels is missing
    const auto rows = mt::read_csv(tmp.file("out.csv"));
    REQUIRE(rows.size() == static_cast<std::size_t>(Q.rows() + 1));
    REQUIRE(rows[0].size() == static_cast<std::size_t>(d));

    NadarayaWatson nw = make_nw({{"evaluation", "exact"}, {"loo_max_points", "0"}});
    nw.fit(X, Z);
    const Eigen::MatrixXd pred = nw.predict(Q);
    const double range = Z.maxCoeff() - Z.minCoeff();
    double worst = 0;
    for (Eigen::Index i = 0; i < Q.rows(); ++i)
      worst = std::max(worst, std::abs(pred(i, 0) - rows[static_cast<std::size_t>(i + 1)][0]));
    for (int k = 0; k < d; ++k) {
      INFO("dimension " << k << ": ours " << nw.bandwidth()(k) << ", statsmodels " << rows[0][static_cast<std::size_t>(k)]);
      CHECK(std::abs(nw.bandwidth()(k) / rows[0][static_cast<std::size_t>(k)] - 1.0) < 0.10);
    }
    INFO("max |ours - statsmodels| / range = " << worst / range);
    CHECK(worst / range < 0.01);
    CHECK(nw.fit_summary().evaluations > 0);
  }
}

TEST_CASE("nadaraya_watson truncated and grid evaluation stay close to the exact sum") {
  const auto data = mt::noisy_curve(2000, 6, 0.03, 3);
  const double range = data.Z.maxCoeff() - data.Z.minCoeff();
  NadarayaWatson exact = make_nw({{"bandwidth_rule", "scott"}, {"evaluation", "exact"}});
  exact.fit(data.X, data.Z);
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<Eigen::Index> pick(0, data.X.rows() - 1);
  std::normal_distribution<double> jitter(0.0, 0.05);
  Eigen::MatrixXd Q(300, 2);
  for (Eigen::Index i = 0; i < Q.rows(); ++i)
    Q.row(i) = data.X.row(pick(rng)) + Eigen::RowVector2d(jitter(rng), jitter(rng));
  const Eigen::MatrixXd ref = exact.predict(Q);
  for (const char* eval : {"truncated", "grid"}) {
    INFO(eval);
    NadarayaWatson nw = make_nw({{"bandwidth_rule", "scott"}, {"evaluation", eval}});
    nw.fit(data.X, data.Z);
    REQUIRE(nw.bandwidth().isApprox(exact.bandwidth()));
    const double err = (nw.predict(Q) - ref).cwiseAbs().maxCoeff() / range;
    INFO("max abs error / range = " << err);
    CHECK(err < 5e-3);
  }
}

TEST_CASE("nadaraya_watson auto drops a grid that cannot resolve h") {
  const auto data = mt::noisy_curve(400, 3, 0.03, 12);
  const Eigen::MatrixXd Q = data.X.topRows(40).array() + 1e-5;
  NadarayaWatson fine = make_nw({{"bandwidth_rule", "scott"}});  // auto: grid at 4 nodes per h
  fine.fit(data.X, data.Z);
  CHECK(fine.fit_summary().grid_nodes > 0);
  CHECK(fine.fit_summary().grid_nodes_per_bandwidth >= 1.0);
  NadarayaWatson coarse = make_nw({{"bandwidth_rule", "fixed"}, {"bandwidth", "1e-4"}});
  coarse.fit(data.X, data.Z);
  CHECK(coarse.fit_summary().grid_nodes == 0);
  NadarayaWatson truncated = make_nw({{"bandwidth_rule", "fixed"}, {"bandwidth", "1e-4"}, {"evaluation", "truncated"}});
  truncated.fit(data.X, data.Z);
  CHECK((coarse.predict(Q).array() == truncated.predict(Q).array()).all());
  NadarayaWatson forced = make_nw({{"bandwidth_rule", "fixed"}, {"bandwidth", "1e-4"}, {"evaluation", "grid"}});
  forced.fit(data.X, data.Z);
  CHECK(forced.fit_summary().grid_nodes > 0);  // an explicit grid is kept (and falls back per query)
  CHECK((forced.predict(Q) - truncated.predict(Q)).cwiseAbs().maxCoeff() < 1e-9);
}

TEST_CASE("nadaraya_watson subsampled truncated LOO lands near the exact LOO bandwidth") {
  const auto data = mt::noisy_curve(1500, 3, 0.03, 11);
  NadarayaWatson exact = make_nw({{"evaluation", "exact"}, {"loo_max_points", "0"}});
  exact.fit(data.X, data.Z);
  NadarayaWatson fast = make_nw({{"loo_max_points", "400"}});
  fast.fit(data.X, data.Z);
  CHECK(fast.fit_summary().loo_points == 400);
  for (Eigen::Index k = 0; k < 2; ++k)
    CHECK(fast.bandwidth()(k) == Approx(exact.bandwidth()(k)).epsilon(0.25));
  // The LOO error at the fast bandwidth, measured exactly on every row, is close to the optimum.
  std::vector<Eigen::Index> all(static_cast<std::size_t>(data.X.rows()));
  std::iota(all.begin(), all.end(), Eigen::Index{0});
  const double at_exact = exact.loo_error(exact.bandwidth(), all, false);
  const double at_fast = exact.loo_error(fast.bandwidth(), all, false);
  CHECK(at_fast <= at_exact * 1.02);
  CHECK(at_fast >= at_exact * (1 - 1e-9));  // the exact optimum is (locally) optimal
}

TEST_CASE("nadaraya_watson windowed LOO resists temporally adjacent near-copies") {
  // A densely sampled trajectory (rows in time order): each row's neighbours in time are
  // near copies with correlated target noise, so classic LOO favours a lookup.
  const Eigen::Index n = 1200;
  std::mt19937_64 rng(13);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd X(n, 2), Z(n, 2);
  double drift = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double phi = 6 * M_PI * static_cast<double>(i) / static_cast<double>(n);  // three laps
    drift = 0.95 * drift + 0.05 * normal(rng);  // slowly varying (autocorrelated) noise
    X.row(i) << std::cos(phi) + 0.02 * normal(rng), std::sin(phi) + 0.02 * normal(rng);
    Z.row(i) << std::sin(2 * phi) + drift, std::cos(3 * phi) + drift;
  }
  NadarayaWatson classic = make_nw({{"evaluation", "exact"}, {"loo_max_points", "0"}});
  classic.fit(X, Z);
  NadarayaWatson windowed = make_nw({{"evaluation", "exact"}, {"loo_max_points", "0"}, {"loo_exclude_window", "10"}});
  windowed.fit(X, Z);
  INFO("classic h " << classic.bandwidth().transpose() << ", windowed h " << windowed.bandwidth().transpose());
  CHECK(windowed.bandwidth()(0) > 1.5 * classic.bandwidth()(0));
  // Truncated and exact windowed CV agree at the same h.
  NadarayaWatson truncated = make_nw({{"loo_exclude_window", "10"}, {"loo_max_points", "0"}});
  truncated.fit(X, Z);
  std::vector<Eigen::Index> rows{0, 1, 5, 300, 600, 1199};
  CHECK(truncated.loo_error(windowed.bandwidth(), rows, true) ==
        Approx(windowed.loo_error(windowed.bandwidth(), rows, false)).epsilon(1e-3));
  CHECK_THROWS_WITH(make_nw({{"loo_exclude_window", "700"}}).fit(X, Z), Catch::Contains("loo_exclude_window = 700"));
  CHECK_THROWS_WITH(make_nw({{"loo_exclude_window", "-1"}}), Catch::Contains("loo_exclude_window"));
}

TEST_CASE("nadaraya_watson save/load gives bit-identical predictions") {
  const auto data = mt::noisy_curve(500, 5, 0.03, 2);
  Eigen::MatrixXd Q = data.X.topRows(50).array() + 0.01;
  Q.row(0) << 9.0, 9.0;  // outside the grid: the fallback path
  for (const char* eval : {"auto", "exact", "truncated", "grid"}) {
    INFO(eval);
    NadarayaWatson nw = make_nw({{"evaluation", eval}, {"loo_max_points", "200"}});
    nw.fit(data.X, data.Z);
    StateArchive archive;
    nw.save(archive);
    CHECK(archive.plugin == "nadaraya_watson");
    NadarayaWatson loaded = make_nw({{"evaluation", eval}});
    loaded.load(archive);
    const Eigen::MatrixXd a = nw.predict(Q), b = loaded.predict(Q);
    CHECK((a.array() == b.array()).all());
    CHECK(loaded.input_dim() == 2);
    CHECK(loaded.output_dim() == 5);
  }
  StateArchive wrong;
  wrong.plugin = "rbf_regression";
  wrong.state_version = NadarayaWatson::kStateVersion;
  NadarayaWatson nw = make_nw();
  CHECK_THROWS_AS(nw.load(wrong), Error);
  StateArchive old;
  old.plugin = "nadaraya_watson";
  old.state_version = 99;
  CHECK_THROWS_AS(nw.load(old), Error);
}

TEST_CASE("nadaraya_watson bad fits and bad queries are clear errors") {
  const auto data = mt::noisy_curve(50, 3, 0.03, 4);
  NadarayaWatson nw = make_nw();
  Eigen::MatrixXd out(2, 3);
  CHECK_THROWS_WITH(nw.predict(data.X.topRows(2), out), Catch::Contains("before fit"));
  CHECK_THROWS_WITH(nw.fit(data.X, data.Z.topRows(49)), Catch::Contains("49"));
  CHECK_THROWS_WITH(nw.fit(data.X.topRows(2), data.Z.topRows(2)), Catch::Contains("at least 3"));
  Eigen::MatrixXd bad = data.X;
  bad(7, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH(nw.fit(bad, data.Z), Catch::Contains("row 7, column 1"));
  Eigen::MatrixXd badz = data.Z;
  badz(3, 0) = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH(nw.fit(data.X, badz), Catch::Contains("Z must be finite"));
  Eigen::MatrixXd dup = data.X;
  dup.row(20) = dup.row(5);
  CHECK_THROWS_WITH(nw.fit(dup, data.Z), Catch::Contains("rows 5 and 20 are identical"));
  Eigen::MatrixXd constant = data.X;
  constant.col(0).setConstant(1.0);
  CHECK_THROWS_WITH(nw.fit(constant, data.Z), Catch::Contains("column 0 is constant"));
  NadarayaWatson grid = make_nw({{"evaluation", "grid"}});
  CHECK_THROWS_WITH(grid.fit(Eigen::MatrixXd::Random(20, 4), Eigen::MatrixXd::Random(20, 1)),
                    Catch::Contains("input dimension <= 3"));

  nw.fit(data.X, data.Z);
  CHECK_THROWS_WITH(nw.predict(Eigen::MatrixXd::Zero(2, 3), out), Catch::Contains("3 columns"));
  Eigen::MatrixXd small(2, 2);
  CHECK_THROWS_WITH(nw.predict(data.X.topRows(2), small), Catch::Contains("expected 2 x 3"));
  Eigen::MatrixXd q = data.X.topRows(2);
  q(1, 0) = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH(nw.predict(q, out), Catch::Contains("queries must be finite"));
}

TEST_CASE("nadaraya_watson handles 12-D inputs (the direct sensors -> pose baseline)") {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Index n = 3000;
  Eigen::MatrixXd latent(n, 2), X(n, 12), Z(n, 20);
  for (Eigen::Index i = 0; i < n; ++i) latent.row(i) << normal(rng), normal(rng);
  const Eigen::MatrixXd A = Eigen::MatrixXd::Random(2, 12), B = Eigen::MatrixXd::Random(2, 20);
  X = (latent * A).array().sin();
  Z = (latent * B).array().cos();
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index k = 0; k < 12; ++k) X(i, k) += 0.02 * normal(rng);
  NadarayaWatson nw = make_nw({{"loo_max_points", "500"}, {"loo_max_evaluations", "120"}});
  nw.fit(X.topRows(2500), Z.topRows(2500));
  const Eigen::MatrixXd pred = nw.predict(X.bottomRows(500));
  const double rmse = std::sqrt((pred - Z.bottomRows(500)).array().square().mean());
  const double sd = std::sqrt((Z.bottomRows(500).rowwise() - Z.bottomRows(500).colwise().mean()).array().square().mean());
  INFO("held-out RMSE " << rmse << " vs target sd " << sd);
  CHECK(rmse < 0.5 * sd);
  CHECK(nw.fit_summary().evaluations <= 120);
}

TEST_CASE("nadaraya_watson grouped prediction equals the weighted kernel sum over the groups") {
  // Three groups of a 4-D problem with a fixed bandwidth. The reference is the formula itself,
  // sum_i c_g(i) k_i z_i / sum_i c_g(i) k_i, summed row by row here; and the decomposition the
  // tracker relies on: sum_g c_g N_g / sum_g c_g D_g with N_g, D_g each group's own sums.
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Index n = 600;
  Eigen::MatrixXd X(n, 4), Z(n, 3);
  std::vector<int> groups(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    const int g = static_cast<int>(i % 3);
    groups[static_cast<std::size_t>(i)] = g;
    for (Eigen::Index k = 0; k < 4; ++k) X(i, k) = normal(rng) + 0.5 * g;
    Z.row(i) << std::sin(X(i, 0)) + g, X(i, 1) * X(i, 2), std::cos(X(i, 3)) - g;
  }
  const Eigen::VectorXd h = Eigen::VectorXd::Constant(4, 0.6);
  Eigen::MatrixXd Q(40, 4);
  for (Eigen::Index i = 0; i < Q.rows(); ++i)
    for (Eigen::Index k = 0; k < 4; ++k) Q(i, k) = 0.8 * normal(rng) + 0.4;
  Q.row(0).setConstant(7.0);  // far from every row: the far-field rule
  Eigen::VectorXd c(3);
  c << 0.7, 0.05, 2.0;
  auto reference = [&](const Eigen::RowVectorXd& q) {
    // Shifted by the nearest distance, as the exact evaluation is, so the far query is defined.
    Eigen::VectorXd d2(n);
    for (Eigen::Index i = 0; i < n; ++i) d2[i] = ((X.row(i) - q).transpose().cwiseQuotient(h)).squaredNorm();
    const double dmin = d2.minCoeff();
    Eigen::RowVectorXd num = Eigen::RowVectorXd::Zero(3);
    double den = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double w = c[groups[static_cast<std::size_t>(i)]] * std::exp(-0.5 * (d2[i] - dmin));
      num += w * Z.row(i);
      den += w;
    }
    return Eigen::RowVectorXd(num / den);
  };
  for (const char* eval : {"exact", "truncated"}) {
    INFO(eval);
    NadarayaWatson nw =
        make_nw({{"bandwidth_rule", "fixed"}, {"bandwidth", "0.6"}, {"evaluation", eval}, {"truncation_radius", "6"}});
    nw.fit_grouped(X, Z, groups);
    CHECK(nw.group_count() == 3);
    Eigen::MatrixXd out(Q.rows(), 3);
    nw.predict_grouped(Q, c, out);
    double worst = 0;
    for (Eigen::Index i = 0; i < Q.rows(); ++i) worst = std::max(worst, (out.row(i) - reference(Q.row(i))).cwiseAbs().maxCoeff());
    INFO("largest difference to the formula " << worst);
    CHECK(worst < 1e-5);  // truncation at 6h drops < exp(-18) of the nearest row's weight per row

    // Equal weights: the ungrouped prediction.
    Eigen::MatrixXd equal(Q.rows(), 3);
    nw.predict_grouped(Q, Eigen::VectorXd::Constant(3, 4.0), equal);
    CHECK((equal - nw.predict(Q)).cwiseAbs().maxCoeff() < 1e-12);

    // A dominant weight approaches that group's own regression (exact sums: truncated, a
    // query with no row of the group inside the radius is answered by the other groups).
    if (std::string(eval) != "exact") continue;
    Eigen::VectorXd one(3);
    one << 1e-9, 1.0, 1e-9;
    Eigen::MatrixXd mostly(Q.rows(), 3);
    nw.predict_grouped(Q.bottomRows(39), one, mostly.bottomRows(39));
    std::vector<Eigen::Index> rows1;
    for (Eigen::Index i = 0; i < n; ++i)
      if (groups[static_cast<std::size_t>(i)] == 1) rows1.push_back(i);
    Eigen::MatrixXd X1(rows1.size(), 4), Z1(rows1.size(), 3);
    for (std::size_t k = 0; k < rows1.size(); ++k) {
      X1.row(static_cast<Eigen::Index>(k)) = X.row(rows1[k]);
      Z1.row(static_cast<Eigen::Index>(k)) = Z.row(rows1[k]);
    }
    NadarayaWatson own = make_nw({{"bandwidth_rule", "fixed"}, {"bandwidth", "0.6"}, {"evaluation", eval}});
    own.fit(X1, Z1);
    CHECK((mostly.bottomRows(39) - own.predict(Q.bottomRows(39))).cwiseAbs().maxCoeff() < 1e-5);
  }
}

TEST_CASE("nadaraya_watson grouped fit: save/load, bad labels and bad weights are clear errors") {
  const auto data = mt::noisy_curve(120, 2, 0.03, 6);
  std::vector<int> groups(120);
  for (std::size_t i = 0; i < groups.size(); ++i) groups[i] = static_cast<int>(i / 40);
  NadarayaWatson nw = make_nw({{"loo_max_points", "60"}});
  NadarayaWatson plain = make_nw({{"loo_max_points", "60"}});
  nw.fit_grouped(data.X, data.Z, groups);
  plain.fit(data.X, data.Z);
  CHECK(plain.group_count() == 0);
  CHECK(nw.bandwidth() == plain.bandwidth());  // the groups play no part in the bandwidth
  StateArchive archive;
  nw.save(archive);
  NadarayaWatson loaded = make_nw();
  loaded.load(archive);
  CHECK(loaded.group_count() == 3);
  Eigen::VectorXd c(3);
  c << 1.0, 0.2, 3.0;
  const Eigen::MatrixXd Q = data.X.topRows(10).array() + 0.01;
  Eigen::MatrixXd a(10, 2), b(10, 2);
  nw.predict_grouped(Q, c, a);
  loaded.predict_grouped(Q, c, b);
  CHECK((a.array() == b.array()).all());

  CHECK_THROWS_WITH(plain.predict_grouped(Q, c, a), Catch::Contains("fitted without groups"));
  CHECK_THROWS_WITH(nw.predict_grouped(Q, Eigen::VectorXd::Ones(2), a), Catch::Contains("2 group weights, the model has 3"));
  Eigen::VectorXd zero = c;
  zero[1] = 0;
  CHECK_THROWS_WITH(nw.predict_grouped(Q, zero, a), Catch::Contains("group weight 1 is 0"));
  zero[1] = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH(nw.predict_grouped(Q, zero, a), Catch::Contains("expected finite and > 0"));
  std::vector<int> bad = groups;
  bad[17] = -1;
  CHECK_THROWS_WITH(nw.fit_grouped(data.X, data.Z, bad), Catch::Contains("row 17 is -1"));
  bad.pop_back();
  CHECK_THROWS_WITH(nw.fit_grouped(data.X, data.Z, bad), Catch::Contains("119 group labels for 120 rows"));
  StateArchive corrupt = archive;
  corrupt.put("groups", Eigen::MatrixXd::Constant(120, 1, 0.5));
  CHECK_THROWS_WITH(loaded.load(corrupt), Catch::Contains("group label of row 0 is 0.5"));
  // A later plain fit forgets the groups.
  nw.fit(data.X, data.Z);
  CHECK(nw.group_count() == 0);
}

TEST_CASE("nadaraya_watson group sums: each group's log kernel mass and mean, recombining to predict_grouped") {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Index n = 500, G = 4;
  Eigen::MatrixXd X(n, 3), Z(n, 2);
  std::vector<int> groups(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    const int g = static_cast<int>(i % G);
    groups[static_cast<std::size_t>(i)] = g;
    for (Eigen::Index k = 0; k < 3; ++k) X(i, k) = normal(rng) + 0.7 * g;
    Z.row(i) << std::sin(X(i, 0)) + g, X(i, 1) - X(i, 2);
  }
  const double h = 0.5;
  Eigen::MatrixXd Q(30, 3);
  for (Eigen::Index i = 0; i < Q.rows(); ++i)
    for (Eigen::Index k = 0; k < 3; ++k) Q(i, k) = normal(rng) + 1.0;
  // The formula: log sum_{i in g} exp(-|q - x_i|^2 / 2h^2) and the group's weighted mean.
  auto reference = [&](const Eigen::RowVectorXd& q, int g, Eigen::RowVectorXd& mean) {
    double top = -INFINITY;
    for (Eigen::Index i = 0; i < n; ++i)
      if (groups[static_cast<std::size_t>(i)] == g) top = std::max(top, -0.5 * (X.row(i) - q).squaredNorm() / (h * h));
    double den = 0;
    mean = Eigen::RowVectorXd::Zero(2);
    for (Eigen::Index i = 0; i < n; ++i) {
      if (groups[static_cast<std::size_t>(i)] != g) continue;
      const double w = std::exp(-0.5 * (X.row(i) - q).squaredNorm() / (h * h) - top);
      den += w;
      mean += w * Z.row(i);
    }
    mean /= den;
    return top + std::log(den);
  };
  Eigen::VectorXd c(G);
  c << 0.3, 1.2, 0.01, 0.5;
  for (const char* eval : {"exact", "truncated"}) {
    INFO(eval);
    NadarayaWatson nw =
        make_nw({{"bandwidth_rule", "fixed"}, {"bandwidth", "0.5"}, {"evaluation", eval}, {"truncation_radius", "8"}});
    nw.fit_grouped(X, Z, groups);
    Eigen::MatrixXd log_mass(Q.rows(), G), means(Q.rows() * G, 2), grouped(Q.rows(), 2);
    nw.predict_group_sums(Q, log_mass, means);
    nw.predict_grouped(Q, c, grouped);
    for (Eigen::Index q = 0; q < Q.rows(); ++q) {
      Eigen::RowVectorXd num = Eigen::RowVectorXd::Zero(2);
      double den = 0;
      for (Eigen::Index g = 0; g < G; ++g) {
        Eigen::RowVectorXd mean;
        const double expect = reference(Q.row(q), static_cast<int>(g), mean);
        CHECK(log_mass(q, g) == Approx(expect).margin(1e-4));
        CHECK((means.row(q * G + g) - mean).cwiseAbs().maxCoeff() < 1e-4);
        const double w = c[g] * std::exp(log_mass(q, g));
        num += w * means.row(q * G + g);
        den += w;
      }
      // The decomposition the tracker relies on gives predict_grouped back.
      CHECK((num / den - grouped.row(q)).cwiseAbs().maxCoeff() < 1e-5);
    }
  }
  NadarayaWatson plain = make_nw({{"bandwidth_rule", "fixed"}, {"bandwidth", "0.5"}});
  plain.fit(X, Z);
  Eigen::MatrixXd lm(1, 1), mm(1, 2);
  CHECK_THROWS_WITH(plain.predict_group_sums(Q.topRows(1), lm, mm), Catch::Contains("without groups"));
  NadarayaWatson nw = make_nw({{"bandwidth_rule", "fixed"}, {"bandwidth", "0.5"}});
  nw.fit_grouped(X, Z, groups);
  CHECK_THROWS_WITH(nw.predict_group_sums(Q.topRows(1), lm, mm), Catch::Contains("expected m x 3, m x 4"));
}

// Far from every row (nothing within truncation_radius), the group sums use the same relative
// cut-off around the nearest row; after a far query the next one looks up the nearest row first.
// Which order a query takes must not change its sums: runs of near and far queries in one call,
// one by one and in reverse give the same numbers, and a far query's masses follow the formula
// relative to its nearest row.
TEST_CASE("nadaraya_watson group sums: far and near queries in any order give the same sums") {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Index n = 400, G = 3, d = 4;
  Eigen::MatrixXd X(n, d), Z(n, 1);
  std::vector<int> groups(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    groups[static_cast<std::size_t>(i)] = static_cast<int>(i % G);
    for (Eigen::Index k = 0; k < d; ++k) X(i, k) = normal(rng) + static_cast<double>(i % G);
    Z(i, 0) = X(i, 0);
  }
  NadarayaWatson nw = make_nw({{"bandwidth_rule", "fixed"}, {"bandwidth", "0.3"}, {"evaluation", "truncated"},
                               {"truncation_radius", "3"}});
  nw.fit_grouped(X, Z, groups);
  // Near (on a training row's neighbourhood) and far (10 bandwidths and more away) in runs.
  const int pattern[] = {0, 1, 1, 1, 0, 0, 1, 0, 1, 1, 0, 0, 0, 1};
  const Eigen::Index m = sizeof pattern / sizeof pattern[0];
  Eigen::MatrixXd Q(m, d);
  for (Eigen::Index q = 0; q < m; ++q) {
    Q.row(q) = X.row((q * 37) % n);
    if (pattern[q]) Q.row(q).array() += 4.0 + 0.5 * static_cast<double>(q % 3);
  }
  Eigen::MatrixXd lm(m, G), means(m * G, 1);
  nw.predict_group_sums(Q, lm, means);
  // One by one, forwards (the hint follows every query) and backwards (other predecessors).
  for (bool backwards : {false, true}) {
    for (Eigen::Index k = 0; k < m; ++k) {
      const Eigen::Index q = backwards ? m - 1 - k : k;
      Eigen::MatrixXd l1(1, G), m1(G, 1);
      nw.predict_group_sums(Q.row(q), l1, m1);
      for (Eigen::Index g = 0; g < G; ++g) {
        if (std::isfinite(lm(q, g))) {
          CHECK(l1(0, g) == lm(q, g));
          CHECK(m1(g, 0) == means(q * G + g, 0));
        } else {
          CHECK_FALSE(std::isfinite(l1(0, g)));
        }
      }
    }
  }
  // A far query: each group's mass relative to the nearest row, cut at (nearest + r^2) in
  // squared bandwidths: log sum_i exp(-(|u_i|^2 - |u_min|^2) / 2) - ... + shift, i.e. the plain log
  // kernel mass of the rows inside the widened radius.
  for (Eigen::Index q = 0; q < m; ++q) {
    if (!pattern[q]) continue;
    const Eigen::ArrayXd d2 = ((X.rowwise() - Q.row(q)).rowwise().squaredNorm().array()) / (0.3 * 0.3);
    const double dmin2 = d2.minCoeff();
    REQUIRE(dmin2 > 9);  // really far: nothing within the 3-bandwidth radius
    for (Eigen::Index g = 0; g < G; ++g) {
      double den = 0;
      for (Eigen::Index i = 0; i < n; ++i)
        if (groups[static_cast<std::size_t>(i)] == g && d2[i] < dmin2 + 9) den += std::exp(-0.5 * (d2[i] - dmin2));
      if (den > 0) {
        CHECK(lm(q, g) == Approx(std::log(den) - 0.5 * dmin2).epsilon(1e-4));
      } else {
        CHECK_FALSE(std::isfinite(lm(q, g)));
      }
    }
  }
}

// ReweightedGroupSums (the readout product): in one search, the plain group sums (exactly
// predict_group_sums') and the sums with each row's kernel times exp(a_i), a_i given per row by
// the caller from the fit-order row index (here a Gaussian kernel on a second feature F that the
// regressor does not index), over the same rows; rows with a_i = -inf drop out of the second
// sums; each set of means only in its column range.
TEST_CASE("nadaraya_watson reweighted group sums: the plain sums and the product kernel's in one search") {
  std::mt19937_64 rng(17);
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Index n = 600, G = 3, d = 3, e = 2;
  Eigen::MatrixXd X(n, d), Z(n, 3), F(e, n);
  std::vector<int> groups(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    const int g = static_cast<int>(i % G);
    groups[static_cast<std::size_t>(i)] = g;
    for (Eigen::Index k = 0; k < d; ++k) X(i, k) = normal(rng) + 0.5 * g;
    for (Eigen::Index k = 0; k < e; ++k) F(k, i) = normal(rng) + (k == 0 ? 1.0 * g : 0.0);
    Z.row(i) << X(i, 0) * X(i, 1), F(0, i), static_cast<double>(g);
  }
  F(0, 7) = std::numeric_limits<double>::quiet_NaN();  // a row without the second feature
  const double h = 0.6, hf = 0.8;
  const Eigen::Vector2d fq(0.7, -0.2);
  auto log_weight = [&](Eigen::Index i) {
    const double d2 = (F.col(i) - fq).squaredNorm();
    return std::isnan(d2) ? -INFINITY : -0.5 * d2 / (hf * hf);
  };
  std::vector<Eigen::Index> seen;
  const ReweightedGroupSums::RowLogWeights weights = [&](const std::vector<Eigen::Index>& rows,
                                                         const std::vector<double>& u2, std::vector<double>& out) {
    REQUIRE(u2.size() == rows.size());
    out.resize(rows.size());
    for (std::size_t k = 0; k < rows.size(); ++k) {
      REQUIRE(rows[k] >= 0);
      REQUIRE(rows[k] < n);
      out[k] = log_weight(rows[k]);
    }
    seen = rows;
  };
  Eigen::MatrixXd Q(12, d);
  for (Eigen::Index q = 0; q < Q.rows(); ++q)
    for (Eigen::Index k = 0; k < d; ++k) Q(q, k) = normal(rng) + 0.5;
  Q.row(11).array() += 9.0;  // far from every row: the far path
  for (const char* eval : {"exact", "truncated"}) {
    INFO(eval);
    NadarayaWatson nw =
        make_nw({{"bandwidth_rule", "fixed"}, {"bandwidth", "0.6"}, {"evaluation", eval}, {"truncation_radius", "4"}});
    nw.fit_grouped(X, Z, groups);
    const ReweightedGroupSums* rw = capability<ReweightedGroupSums>(nw);
    REQUIRE(rw != nullptr);
    CHECK(rw->training_rows() == n);
    for (Eigen::Index q = 0; q < Q.rows(); ++q) {
      INFO("query " << q);
      Eigen::MatrixXd lm(1, G), mm(G, 3), lm2(1, G), mm2(G, 3), plain_lm(1, G), plain_mm(G, 3);
      rw->predict_group_sums_reweighted(Q.row(q), weights, lm, mm, lm2, mm2, {}, {});
      nw.predict_group_sums(Q.row(q), plain_lm, plain_mm);
      for (Eigen::Index g = 0; g < G; ++g) {
        if (std::isfinite(plain_lm(0, g))) {
          CHECK(lm(0, g) == Approx(plain_lm(0, g)).margin(1e-12));
          CHECK((mm.row(g) - plain_mm.row(g)).cwiseAbs().maxCoeff() < 1e-9);
        } else {
          CHECK_FALSE(std::isfinite(lm(0, g)));
        }
      }
      // The product kernel over the rows the search found (every row in exact mode; in
      // truncated mode those within the reach, which the exact sums of the found rows give).
      std::vector<bool> found(static_cast<std::size_t>(n), false);
      for (Eigen::Index r : seen) found[static_cast<std::size_t>(r)] = true;
      if (std::string(eval) == "exact") CHECK(seen.size() == static_cast<std::size_t>(n));
      // log sum over the found rows of group g of the kernel (times exp(a_i) when `product`),
      // and the weighted mean of Z.
      auto sums = [&](Eigen::Index g, bool product, Eigen::RowVector3d& mean) {
        double top = -INFINITY;
        auto exponent = [&](Eigen::Index i) {
          return -0.5 * (X.row(i) - Q.row(q)).squaredNorm() / (h * h) + (product ? log_weight(i) : 0.0);
        };
        for (Eigen::Index i = 0; i < n; ++i)
          if (found[static_cast<std::size_t>(i)] && groups[static_cast<std::size_t>(i)] == g)
            top = std::max(top, exponent(i));
        double den = 0;
        mean.setZero();
        for (Eigen::Index i = 0; i < n; ++i) {
          if (!found[static_cast<std::size_t>(i)] || groups[static_cast<std::size_t>(i)] != g || !std::isfinite(exponent(i)))
            continue;
          const double w = std::exp(exponent(i) - top);
          den += w;
          mean += w * Z.row(i);
        }
        mean /= den;
        return den > 0 ? top + std::log(den) : -INFINITY;
      };
      for (Eigen::Index g = 0; g < G; ++g) {
        Eigen::RowVector3d plain_mean, product_mean;
        const double plain = sums(g, false, plain_mean), product = sums(g, true, product_mean);
        if (std::isfinite(product)) {
          // The same additive constant as the plain sums.
          CHECK(lm2(0, g) - lm(0, g) == Approx(product - plain).margin(1e-6));
          CHECK((mm2.row(g) - product_mean).cwiseAbs().maxCoeff() < 1e-5);
        } else {
          CHECK_FALSE(std::isfinite(lm2(0, g)));
        }
      }
    }
    // Column ranges: only the asked columns are written.
    Eigen::MatrixXd lm(1, G), mm = Eigen::MatrixXd::Constant(G, 3, 42.0), lm2(1, G),
                    mm2 = Eigen::MatrixXd::Constant(G, 3, 42.0), full_lm(1, G), full_mm(G, 3), full_lm2(1, G), full_mm2(G, 3);
    rw->predict_group_sums_reweighted(Q.row(0), weights, full_lm, full_mm, full_lm2, full_mm2, {}, {});
    rw->predict_group_sums_reweighted(Q.row(0), weights, lm, mm, lm2, mm2, {2, -1}, {0, 2});
    CHECK((mm.col(2) - full_mm.col(2)).cwiseAbs().maxCoeff() == 0.0);
    CHECK((mm.leftCols(2).array() == 42.0).all());
    CHECK((mm2.leftCols(2) - full_mm2.leftCols(2)).cwiseAbs().maxCoeff() == 0.0);
    CHECK((mm2.col(2).array() == 42.0).all());
    CHECK(lm == full_lm);
    CHECK(lm2 == full_lm2);
    CHECK_THROWS_WITH(rw->predict_group_sums_reweighted(Q.row(0), weights, lm, mm, lm2, mm2, {0, 4}, {}),
                      Catch::Contains("not within the 3 outputs"));
    CHECK_THROWS_WITH(rw->predict_group_sums_reweighted(Q.topRows(2), weights, lm, mm, lm2, mm2, {}, {}),
                      Catch::Contains("expected 1 x 3"));
    const ReweightedGroupSums::RowLogWeights bad = [](const std::vector<Eigen::Index>& rows, const std::vector<double>&,
                                                      std::vector<double>& out) {
      out.assign(rows.size(), std::numeric_limits<double>::quiet_NaN());
    };
    CHECK_THROWS_WITH(rw->predict_group_sums_reweighted(Q.row(0), bad, lm, mm, lm2, mm2, {}, {}),
                      Catch::Contains("expected finite or -inf"));
  }
  NadarayaWatson plain = make_nw({{"bandwidth_rule", "fixed"}, {"bandwidth", "0.6"}});
  plain.fit(X, Z);
  Eigen::MatrixXd lm(1, 1), mm(1, 3);
  CHECK_THROWS_WITH(plain.predict_group_sums_reweighted(Q.row(0), weights, lm, mm, lm, mm, {}, {}),
                    Catch::Contains("without groups"));
}
