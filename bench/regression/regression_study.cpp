// What the Nadaraya-Watson approximations cost (issue 4, points 2 and 7), measured on a
// noisy closed curve (N = 5000 in 2-D, 60 smooth outputs):
//  A. LOO bandwidth selection: exact LOO over all rows vs subsampled rows and truncated
//     kernels — the bandwidth found, and its LOO error measured exactly on all rows.
//  B. Evaluation: truncated and grid predictions vs the exact sum on 400 particle-like
//     queries — max and RMS abs error relative to the target range.
//
//   ninja -C build-h4 regression_study && build-h4/bench/regression_study
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <numeric>
#include <random>
#include <string>

#include "curve_data.hpp"
#include "manitrack/sdk/parameters.hpp"
#include "nadaraya_watson.hpp"

using manitrack::plugins::NadarayaWatson;

namespace {

NadarayaWatson make_nw(const std::map<std::string, std::string>& overrides) {
  std::map<std::string, std::string> values;
  for (const auto& s : NadarayaWatson::parameters()) values[s.name] = s.default_value;
  for (const auto& [k, v] : overrides) values[k] = v;
  return NadarayaWatson(manitrack::resolve_parameters(NadarayaWatson::parameters(), values, "[study]"));
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main() {
  const Eigen::Index n = 5000, d_out = 60;
  const auto data = manitrack::test::noisy_curve(n, d_out, 0.03, 1);
  const double range = data.Z.maxCoeff() - data.Z.minCoeff();
  std::vector<Eigen::Index> all(static_cast<std::size_t>(n));
  std::iota(all.begin(), all.end(), Eigen::Index{0});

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

  // B. Evaluation accuracy on particle-like queries: training points plus a random-walk step.
  std::mt19937_64 rng(2);
  std::uniform_int_distribution<Eigen::Index> pick(0, n - 1);
  std::normal_distribution<double> step(0.0, 0.02);
  Eigen::MatrixXd Q(400, 2);
  for (Eigen::Index i = 0; i < Q.rows(); ++i) Q.row(i) = data.X.row(pick(rng)) + Eigen::RowVector2d(step(rng), step(rng));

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
  return 0;
}
