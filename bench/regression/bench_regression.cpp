// Batch prediction speed of the regression plugins (issue 4, point 7): 400 query points
// against 5,000 training points in 2-D with 60 outputs; target <= 0.2 ms per batch on
// one core. Data: a noisy closed curve (the shape of a cyclic activity's embedding),
// bandwidth tuned by LOO once and shared by every evaluation mode through save/load.
//
//   ninja -C build-h4 bench_regression && build-h4/bench/bench_regression
#include <benchmark/benchmark.h>

#include <map>
#include <random>
#include <string>

#include "curve_data.hpp"
#include "manitrack/sdk/archive.hpp"
#include "manitrack/sdk/parameters.hpp"
#include "nadaraya_watson/nadaraya_watson.hpp"
#include "rbf_regression/rbf_regression.hpp"

namespace {

using manitrack::plugins::NadarayaWatson;
using manitrack::plugins::RbfRegression;

constexpr Eigen::Index kTrain = 5000, kQueries = 400, kOutputs = 60;

NadarayaWatson make_nw(const std::string& evaluation) {
  std::map<std::string, std::string> values;
  for (const auto& s : NadarayaWatson::parameters()) values[s.name] = s.default_value;
  values["evaluation"] = evaluation;
  return NadarayaWatson(manitrack::resolve_parameters(NadarayaWatson::parameters(), values, "[bench]"));
}

struct Setup {
  manitrack::test::CurveData data = manitrack::test::noisy_curve(kTrain, kOutputs, 0.03, 1);
  Eigen::MatrixXd queries{kQueries, 2};
  manitrack::StateArchive archive;
  Setup() {
    NadarayaWatson nw = make_nw("truncated");
    nw.fit(data.X, data.Z);
    nw.save(archive);
    // Particles: training points moved by a small random-walk step.
    std::mt19937_64 rng(2);
    std::uniform_int_distribution<Eigen::Index> pick(0, kTrain - 1);
    std::normal_distribution<double> step(0.0, 0.02);
    for (Eigen::Index i = 0; i < kQueries; ++i)
      queries.row(i) = data.X.row(pick(rng)) + Eigen::RowVector2d(step(rng), step(rng));
  }
};

const Setup& setup() {
  static const Setup s;
  return s;
}

void BM_NadarayaWatsonPredict(benchmark::State& state, const char* evaluation) {
  NadarayaWatson nw = make_nw(evaluation);
  nw.load(setup().archive);
  Eigen::MatrixXd out(kQueries, kOutputs);
  for (auto _ : state) {
    nw.predict(setup().queries, out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.counters["h0"] = nw.bandwidth()(0);
  state.counters["h1"] = nw.bandwidth()(1);
}
BENCHMARK_CAPTURE(BM_NadarayaWatsonPredict, exact, "exact")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_NadarayaWatsonPredict, truncated, "truncated")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_NadarayaWatsonPredict, grid, "grid")->Unit(benchmark::kMillisecond);

// The LOO fit itself (N = 5000, 2000 evaluation rows, truncated sums).
void BM_NadarayaWatsonFitLoo(benchmark::State& state) {
  const auto& d = setup().data;
  for (auto _ : state) {
    NadarayaWatson nw = make_nw("truncated");
    nw.fit(d.X, d.Z);
    state.counters["evaluations"] = nw.fit_summary().evaluations;
  }
}
BENCHMARK(BM_NadarayaWatsonFitLoo)->Unit(benchmark::kMillisecond)->Iterations(1);

// RBF regression on the same data: 300 k-means centres, tuned once, exact vs grid.
const manitrack::StateArchive& rbf_archive() {
  static const manitrack::StateArchive archive = [] {
    std::map<std::string, std::string> values;
    for (const auto& s : RbfRegression::parameters()) values[s.name] = s.default_value;
    RbfRegression rbf(manitrack::resolve_parameters(RbfRegression::parameters(), values, "[bench]"));
    rbf.fit(setup().data.X, setup().data.Z);
    manitrack::StateArchive a;
    rbf.save(a);
    return a;
  }();
  return archive;
}

void BM_RbfPredict(benchmark::State& state, const char* evaluation) {
  std::map<std::string, std::string> values;
  for (const auto& s : RbfRegression::parameters()) values[s.name] = s.default_value;
  values["evaluation"] = evaluation;
  RbfRegression rbf(manitrack::resolve_parameters(RbfRegression::parameters(), values, "[bench]"));
  rbf.load(rbf_archive());
  Eigen::MatrixXd out(kQueries, kOutputs);
  for (auto _ : state) {
    rbf.predict(setup().queries, out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.counters["width"] = rbf.width();
}
BENCHMARK_CAPTURE(BM_RbfPredict, exact, "exact")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_RbfPredict, grid, "grid")->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
