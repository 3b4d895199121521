// What the Nadaraya-Watson approximations cost (issue 4, points 2 and 7), measured on a
// noisy closed curve (N = 5000 in 2-D, 60 smooth outputs):
//  A. LOO bandwidth selection: exact LOO over all rows vs subsampled rows and truncated
//     kernels — the bandwidth found, and its LOO error measured exactly on all rows.
//  B. Evaluation: truncated and grid predictions vs the exact sum on 400 particle-like
//     queries — max and RMS abs error relative to the target range.
//  C. The same for rbf_regression's grid (300 k-means centres, tuned).
//  D. The direct-regression shape: 12-D inputs -> 63-D outputs, N = 20,000: LOO fit
//     time and prediction time per batch of 1 and of 400 rows (truncated kd-tree).
//
//   ninja -C build-h4 regression_study && build-h4/bench/regression_study [ABCD]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <numeric>
#include <random>
#include <string>

#include "curve_data.hpp"
#include "manitrack/sdk/parameters.hpp"
#include "nadaraya_watson/nadaraya_watson.hpp"
#include "rbf_regression/rbf_regression.hpp"

using manitrack::plugins::NadarayaWatson;
using manitrack::plugins::RbfRegression;

namespace {

NadarayaWatson make_nw(const std::map<std::string, std::string>& overrides) {
  return NadarayaWatson(manitrack::resolve_parameters(NadarayaWatson::parameters(), overrides, "[study]"));
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  // Parts to run (default all): e.g. `regression_study BD`.
  const std::string parts = argc > 1 ? argv[1] : "ABCD";
  auto want = [&](char part) { return parts.find(part) != std::string::npos; };
  const Eigen::Index n = 5000, d_out = 60;
  const auto data = manitrack::test::noisy_curve(n, d_out, 0.03, 1);
  const double range = data.Z.maxCoeff() - data.Z.minCoeff();
  std::vector<Eigen::Index> all(static_cast<std::size_t>(n));
  std::iota(all.begin(), all.end(), Eigen::Index{0});

  if (want('A')) {
  std::printf("A. LOO bandwidth selection, N = %ld, 2-D -> %ld-D\n", static_cast<long>(n), static_cast<long>(d_out));
  std::printf("%-34s %10s %10s %12s %10s %6s %8s\n", "variant", "h0", "h1", "CV exact,all", "excess", "evals", "seconds");
  struct Variant { const char* label; std::map<std::string, std::string> p; };
  const Variant variants[] = {
      {"exact sums, all rows (reference)", {{"evaluation", "exact"}, {"loo_max_points", "0"}}},
      {"truncated r=4, all rows", {{"loo_max_points", "0"}}},
      {"truncated r=4, 2000 rows (default)", {}},
      {"truncated r=4, 500 rows", {{"loo_max_points", "500"}}},
      {"truncated r=3, 2000 rows", {{"truncation_radius", "3"}}},
      {"scalar h, truncated r=4, 2000 rows", {{"bandwidth_mode", "scalar"}}},
  };
  NadarayaWatson reference = make_nw({{"evaluation", "exact"}, {"bandwidth_rule", "fixed"}});
  reference.fit(data.X, data.Z);  // holds the data for exact CV of any h
  double cv_ref = 0;
  for (const auto& v : variants) {
    NadarayaWatson nw = make_nw(v.p);
    const auto t0 = std::chrono::steady_clock::now();
    nw.fit(data.X, data.Z);
    const double secs = seconds_since(t0);
    const double cv = reference.loo_error(nw.bandwidth(), all, false);
    if (cv_ref == 0) cv_ref = cv;
    std::printf("%-34s %10.5f %10.5f %12.6f %9.3f%% %6d %8.2f\n", v.label, nw.bandwidth()(0), nw.bandwidth()(1), cv,
                100.0 * (cv / cv_ref - 1.0), nw.fit_summary().evaluations, secs);
  }

  }

  // B. Evaluation accuracy on particle-like queries: training points plus a random-walk step.
  std::mt19937_64 rng(2);
  std::uniform_int_distribution<Eigen::Index> pick(0, n - 1);
  std::normal_distribution<double> step(0.0, 0.02);
  Eigen::MatrixXd Q(400, 2);
  for (Eigen::Index i = 0; i < Q.rows(); ++i) Q.row(i) = data.X.row(pick(rng)) + Eigen::RowVector2d(step(rng), step(rng));

  if (want('B')) {
  NadarayaWatson tuned = make_nw({});
  tuned.fit(data.X, data.Z);
  manitrack::StateArchive archive;
  tuned.save(archive);
  std::printf("\nB. Evaluation vs exact sum, 400 queries, LOO h = (%.5f, %.5f); errors relative to the target range %.3f\n",
              tuned.bandwidth()(0), tuned.bandwidth()(1), range);
  std::printf("%-8s %-40s %10s %10s %10s %10s\n", "h scale", "mode", "max err", "RMS err", "nodes", "ms/batch");
  for (const double scale : {1.0, 3.0}) {
    manitrack::StateArchive scaled = archive;
    Eigen::MatrixXd h = archive.get_matrix("bandwidth") * scale;
    scaled.put("bandwidth", h);
    NadarayaWatson exact = make_nw({{"evaluation", "exact"}});
    exact.load(scaled);
    const Eigen::MatrixXd ref = exact.predict(Q);
    struct Mode { std::string label; std::map<std::string, std::string> p; };
    const std::vector<Mode> modes = {
        {"truncated r=4 (default)", {{"evaluation", "truncated"}}},
        {"truncated r=3", {{"evaluation", "truncated"}, {"truncation_radius", "3"}}},
        {"grid 4 nodes/h, cap 65536 (default)", {{"evaluation", "grid"}}},
        {"grid 2 nodes/h", {{"evaluation", "grid"}, {"grid_nodes_per_bandwidth", "2"}}},
        {"grid 4 nodes/h, cap 262144", {{"evaluation", "grid"}, {"grid_max_nodes", "262144"}}},
        {"grid 8 nodes/h, cap 1048576", {{"evaluation", "grid"}, {"grid_nodes_per_bandwidth", "8"}, {"grid_max_nodes", "1048576"}}},
    };
    for (const auto& m : modes) {
      NadarayaWatson nw = make_nw(m.p);
      nw.load(scaled);
      Eigen::MatrixXd out(Q.rows(), d_out);
      nw.predict(Q, out);
      // Best of 5 rounds of 20 batches: the machine is shared, the minimum is the cost.
      double ms = 1e30;
      for (int round = 0; round < 5; ++round) {
        const int reps = 20;
        const auto t0 = std::chrono::steady_clock::now();
        for (int r = 0; r < reps; ++r) nw.predict(Q, out);
        ms = std::min(ms, 1e3 * seconds_since(t0) / reps);
      }
      const Eigen::ArrayXXd err = (out - ref).array().abs() / range;
      std::printf("%-8.1f %-40s %10.2e %10.2e %10ld %10.3f\n", scale, m.label.c_str(), err.maxCoeff(),
                  std::sqrt(err.square().mean()), static_cast<long>(nw.fit_summary().grid_nodes), ms);
    }
  }

  }

  // C. RBF grid vs exact.
  if (want('C')) {
    std::map<std::string, std::string> values;
    for (const auto& s : RbfRegression::parameters()) values[s.name] = s.default_value;
    values["evaluation"] = "exact";
    RbfRegression exact(manitrack::resolve_parameters(RbfRegression::parameters(), values, "[study]"));
    const auto t0 = std::chrono::steady_clock::now();
    exact.fit(data.X, data.Z);
    const double fit_s = seconds_since(t0);
    manitrack::StateArchive archive_rbf;
    exact.save(archive_rbf);
    const Eigen::MatrixXd ref = exact.predict(Q);
    const auto& s = exact.fit_summary();
    std::printf("\nC. rbf_regression, 300 k-means centres, tuned width %.4f ridge %.3g (held-out MSE %.4f, %d evaluations, fit %.1f s)\n",
                s.width, s.ridge, s.validation_error, s.evaluations, fit_s);
    std::printf("%-40s %10s %10s %10s\n", "mode", "max err", "RMS err", "nodes");
    for (const char* res : {"2", "4", "8"}) {
      values["evaluation"] = "grid";
      values["grid_resolution"] = res;
      values["grid_max_nodes"] = "262144";
      RbfRegression grid(manitrack::resolve_parameters(RbfRegression::parameters(), values, "[study]"));
      grid.load(archive_rbf);
      const Eigen::ArrayXXd err = (grid.predict(Q) - ref).array().abs() / range;
      std::printf("grid resolution %-24s %10.2e %10.2e %10ld\n", res, err.maxCoeff(), std::sqrt(err.square().mean()),
                  static_cast<long>(grid.fit_summary().grid_nodes));
    }
  }

  // D. 12-D sensors -> 63-D pose shape, N = 20,000 (a 3-D latent manifold seen through
  // smooth maps plus noise, like sensor readings of a set of activities).
  if (want('D')) {
    const Eigen::Index n12 = 20000, d_in = 12, d_pose = 63;
    std::mt19937_64 g(4);
    std::normal_distribution<double> normal(0.0, 1.0);
    Eigen::MatrixXd latent(n12, 3);
    for (Eigen::Index i = 0; i < n12; ++i) latent.row(i) << normal(g), normal(g), normal(g);
    const Eigen::MatrixXd A = Eigen::MatrixXd::Random(3, d_in), B = Eigen::MatrixXd::Random(3, d_pose);
    Eigen::MatrixXd S = (latent * A).array().sin(), Y = (latent * B).array().cos();
    for (Eigen::Index i = 0; i < n12; ++i)
      for (Eigen::Index k = 0; k < d_in; ++k) S(i, k) += 0.02 * normal(g);
    NadarayaWatson nw = make_nw({});
    auto t0 = std::chrono::steady_clock::now();
    nw.fit(S.topRows(n12 - 400), Y.topRows(n12 - 400));
    const double fit_s = seconds_since(t0);
    const Eigen::MatrixXd Sq = S.bottomRows(400), Yq = Y.bottomRows(400);
    Eigen::MatrixXd out(400, d_pose), one(1, d_pose);
    double batch_ms = 1e30, row_us = 1e30;
    for (int round = 0; round < 3; ++round) {
      t0 = std::chrono::steady_clock::now();
      nw.predict(Sq, out);
      batch_ms = std::min(batch_ms, 1e3 * seconds_since(t0));
      t0 = std::chrono::steady_clock::now();
      for (Eigen::Index i = 0; i < 400; ++i) nw.predict(Sq.row(i), one);
      row_us = std::min(row_us, 1e6 * seconds_since(t0) / 400);
    }
    const double rmse = std::sqrt((out - Yq).array().square().mean());
    std::printf("\nD. 12-D -> 63-D, N = %ld: LOO fit %.1f s (%d evaluations, %ld LOO rows), predict 400 rows %.2f ms, "
                "one row %.1f us, held-out RMSE %.4f (target sd %.3f)\n",
                static_cast<long>(n12 - 400), fit_s, nw.fit_summary().evaluations,
                static_cast<long>(nw.fit_summary().loo_points), batch_ms, row_us, rmse,
                std::sqrt((Yq.rowwise() - Yq.colwise().mean()).array().square().mean()));
  }
  return 0;
}
