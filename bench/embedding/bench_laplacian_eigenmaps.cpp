// Laplacian Eigenmaps fit_transform on synthetic poses: a smooth closed 1-D motion cycle
// (random sinusoids of the phase, like a periodic activity) in 60-D plus Gaussian noise,
// split into recordings of 200 frames. Run single-threaded (Eigen is not built with
// OpenMP here), e.g.  build-h3/bench/bench_embedding --benchmark_min_time=1
#include <cmath>
#include <random>

#include <benchmark/benchmark.h>

#include "laplacian_eigenmaps/laplacian_eigenmaps.hpp"

namespace {

using manitrack::plugins::LaplacianEigenmaps;

Eigen::MatrixXd synthetic_poses(Eigen::Index n, Eigen::Index dims, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::VectorXd harmonic(dims), phase(dims), amp(dims);
  for (Eigen::Index d = 0; d < dims; ++d) {
    harmonic[d] = 1.0 + std::floor(3.0 * u(rng));
    phase[d] = 6.283185307179586 * u(rng);
    amp[d] = 0.2 + u(rng);
  }
  Eigen::MatrixXd Y(n, dims);
  for (Eigen::Index i = 0; i < n; ++i) {
    // ~35 cycles over the data set, with a slowly varying speed
    const double s = 6.283185307179586 * 35.0 * static_cast<double>(i) / static_cast<double>(n);
    for (Eigen::Index d = 0; d < dims; ++d) Y(i, d) = amp[d] * std::sin(harmonic[d] * s + phase[d]) + 0.05 * g(rng);
  }
  return Y;
}

std::vector<Eigen::Index> recordings(Eigen::Index n, Eigen::Index length) {
  std::vector<Eigen::Index> s;
  for (Eigen::Index r = 0; r < n; r += length) s.push_back(r);
  return s;
}

void BM_LaplacianEigenmaps(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  const Eigen::MatrixXd Y = synthetic_poses(n, 60, 1);
  const auto starts = recordings(n, 200);
  const char* solver = state.range(1) == 0 ? "shift_invert" : "lanczos";
  const auto values = manitrack::resolve_parameters(LaplacianEigenmaps::parameters(),
                                                    {{"eigensolver", solver}}, "[bench]");
  for (auto _ : state) {
    LaplacianEigenmaps le(values);
    benchmark::DoNotOptimize(le.fit_transform(Y, starts));
  }
  state.SetLabel(solver);
}

}  // namespace

BENCHMARK(BM_LaplacianEigenmaps)->Args({2000, 0})->Args({10000, 0})->Args({10000, 1})
    ->Unit(benchmark::kMillisecond)->Iterations(1);

BENCHMARK_MAIN();
