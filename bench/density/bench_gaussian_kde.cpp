// Gaussian KDE: batch log density of 400 queries against 5,000 training points in 2-D
// (the tracker's particles against one activity's prior), for every evaluation mode, and
// the accuracy of the grid against the exact sum as counters (max_abs_err / mean_abs_err
// of the natural-log density over the same 400 queries).
//
// Data: a noisy ring with a denser arc and a spur, ~unit variance (the shape of a
// Laplacian Eigenmaps embedding of a periodic motion); queries are samples of the prior
// itself, like particles drawn from it. Bandwidth: Scott's rule, or the leave-one-out
// factor (much smaller: a larger, harder grid).
//   build-h3/bench/bench_density
#include <cmath>
#include <random>

#include <benchmark/benchmark.h>

#include "gaussian_kde/gaussian_kde.hpp"

namespace {

using manitrack::plugins::GaussianKde;

Eigen::MatrixXd ring(Eigen::Index n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::MatrixXd X(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (u(rng) < 0.1) {
      const double s = u(rng);
      X.row(i) << 1.4 + 0.8 * s + 0.05 * g(rng), 0.3 * s + 0.05 * g(rng);
    } else {
      double a = 6.283185307179586 * u(rng);
      if (u(rng) < 0.3) a *= 0.25;
      const double r = 1.4 + 0.08 * g(rng);
      X.row(i) << r * std::cos(a), 0.8 * r * std::sin(a);
    }
  }
  return X;
}

const Eigen::MatrixXd& training() {
  static const Eigen::MatrixXd X = ring(5000, 1);
  return X;
}

GaussianKde make(const std::string& rule, const std::string& evaluation, const std::string& resolution = "4") {
  return GaussianKde(manitrack::resolve_parameters(
      GaussianKde::parameters(), {{"rule", rule}, {"evaluation", evaluation}, {"grid_resolution", resolution}},
      "[bench]"));
}

const char* kEval[] = {"exact", "truncated", "grid"};
const char* kRule[] = {"scott", "loo"};

void BM_KdeLogDensity(benchmark::State& state) {
  const std::string evaluation = kEval[state.range(0)], rule = kRule[state.range(1)];
  const std::string resolution = std::to_string(state.range(2));
  GaussianKde kde = make(rule, evaluation, resolution);
  kde.fit(training());
  Eigen::MatrixXd Q(400, 2);
  manitrack::Rng rng(2);
  kde.sample(rng, Q);
  Eigen::VectorXd out(400);
  for (auto _ : state) {
    kde.log_density(Q, out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  Eigen::VectorXd exact(400);
  kde.log_density_exact(Q, exact);
  const Eigen::ArrayXd err = (out - exact).array().abs();
  state.counters["max_abs_err"] = err.maxCoeff();
  state.counters["mean_abs_err"] = err.mean();
  state.counters["factor"] = kde.factor();
  state.counters["grid_nodes"] = static_cast<double>(kde.grid_nodes());
  state.SetLabel(evaluation + "/" + rule + (evaluation == "grid" ? "/res" + resolution : ""));
}

// Fit time; for rule = loo, range(2) is loo_max_points (the subset the leave-one-out
// likelihood is evaluated on): the counter `factor` shows what the subset costs in
// bandwidth against loo_max_points = 5000 (every row).
void BM_KdeFit(benchmark::State& state) {
  const std::string evaluation = kEval[state.range(0)], rule = kRule[state.range(1)];
  const std::string loo_points = std::to_string(state.range(2));
  double factor = 0;
  for (auto _ : state) {
    GaussianKde kde(manitrack::resolve_parameters(
        GaussianKde::parameters(), {{"rule", rule}, {"evaluation", evaluation}, {"loo_max_points", loo_points}},
        "[bench]"));
    kde.fit(training());
    factor = kde.factor();
    benchmark::DoNotOptimize(factor);
  }
  state.counters["factor"] = factor;
  state.SetLabel(evaluation + "/" + rule + (rule == "loo" ? "/loo_max_points " + loo_points : ""));
}

// 3-D (issue 14: d_x = 3 is a supported path): 400 queries against 2,000 points on a curved
// 3-D sheet (one activity's prior at d_x = 3, the tracker's 400 particles), exact, truncated and
// grid (what evaluation = auto picks in 3-D), with the grid's error against the exact sum.
Eigen::MatrixXd sheet(Eigen::Index n, unsigned seed) {
  const Eigen::MatrixXd r = ring(n, seed);
  std::mt19937_64 rng(seed + 1);
  std::normal_distribution<double> g(0.0, 0.1);
  Eigen::MatrixXd X(n, 3);
  X.leftCols(2) = r;
  for (Eigen::Index i = 0; i < n; ++i) X(i, 2) = 0.4 * r(i, 0) * r(i, 0) - 0.3 * r(i, 1) + g(rng);
  return X;
}

void BM_KdeLogDensity3D(benchmark::State& state) {
  const std::string evaluation = kEval[state.range(0)];
  static const Eigen::MatrixXd X = sheet(2000, 3);
  GaussianKde kde = make("scott", evaluation);
  kde.fit(X);
  Eigen::MatrixXd Q(400, 3);
  manitrack::Rng rng(2);
  kde.sample(rng, Q);
  Eigen::VectorXd out(400);
  for (auto _ : state) {
    kde.log_density(Q, out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  Eigen::VectorXd exact(400);
  kde.log_density_exact(Q, exact);
  const Eigen::ArrayXd err = (out - exact).array().abs();
  state.counters["max_abs_err"] = err.maxCoeff();
  state.counters["mean_abs_err"] = err.mean();
  state.counters["grid_nodes"] = static_cast<double>(kde.grid_nodes());
  state.SetLabel(evaluation + "/3-D");
}

// Fit time in 3-D (the grid is built at fit and again at load).
void BM_KdeFit3D(benchmark::State& state) {
  const std::string evaluation = kEval[state.range(0)];
  static const Eigen::MatrixXd X = sheet(2000, 3);
  for (auto _ : state) {
    GaussianKde kde = make("scott", evaluation);
    kde.fit(X);
    benchmark::DoNotOptimize(kde.grid_nodes());
  }
  state.SetLabel(evaluation + "/3-D");
}

}  // namespace

BENCHMARK(BM_KdeLogDensity3D)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_KdeFit3D)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_KdeLogDensity)
    ->Args({0, 0, 4})->Args({1, 0, 4})->Args({2, 0, 2})->Args({2, 0, 4})->Args({2, 0, 8})
    ->Args({0, 1, 4})->Args({1, 1, 4})->Args({2, 1, 4})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_KdeFit)
    ->Args({0, 0, 1000})->Args({2, 0, 1000})->Args({2, 1, 1000})->Args({0, 1, 250})->Args({0, 1, 5000})
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
