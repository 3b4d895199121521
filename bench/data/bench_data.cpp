// Data-side timings on the real data ($MANITRACK_DATA or ../shared/data; benchmarks that
// need it are skipped when it is absent). Run: build/bench/bench_data
#include <benchmark/benchmark.h>

#include <filesystem>

#include "manitrack/data/bvh.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/data/metrics.hpp"

using namespace manitrack::data;

namespace {

std::vector<std::string> bandai2_files() {
  std::vector<std::string> out;
  try {
    const std::string dir = data_root() + "/bandai-namco/dataset-2/data";
    for (const auto& e : std::filesystem::directory_iterator(dir))
      if (e.path().extension() == ".bvh") out.push_back(e.path().string());
  } catch (const std::exception&) {
  }
  return out;
}

// All 420 bandai-10 files: read + parse (the cost every training run pays first).
void BM_ParseBandai10(benchmark::State& state) {
  const auto files = bandai2_files();
  if (files.empty()) return state.SkipWithError("no data");
  std::int64_t bytes = 0;
  for (auto _ : state) {
    for (const auto& f : files) {
      const BvhFile b = read_bvh(f);
      benchmark::DoNotOptimize(b.frames.data());
    }
  }
  for (const auto& f : files) bytes += static_cast<std::int64_t>(std::filesystem::file_size(f));
  state.SetBytesProcessed(bytes * state.iterations());
}
BENCHMARK(BM_ParseBandai10)->Unit(benchmark::kMillisecond)->Iterations(3);

// A whole fold: parse, FK, body-model fit, encoding, positions, noisy sensors, test sequences.
void BM_LoadFoldBandai10Take6(benchmark::State& state) {
  if (bandai2_files().empty()) return state.SkipWithError("no data");
  FoldOptions o;
  o.noise.enabled = true;
  for (auto _ : state) {
    const Fold f = load_fold("bandai-10/take-6", o);
    benchmark::DoNotOptimize(f.train.size());
  }
}
BENCHMARK(BM_LoadFoldBandai10Take6)->Unit(benchmark::kMillisecond)->Iterations(3);

// Decoding y -> joint positions: one pose (the tracker, per frame) and a batch (evaluation).
void BM_DecodePositions(benchmark::State& state) {
  const auto files = bandai2_files();
  if (files.empty()) return state.SkipWithError("no data");
  const std::vector<MotionFile> mf = {load_motion_file(files.front())};
  const std::vector<Recording> r = make_recordings(mf, FoldOptions{});
  const BodyModel& b = *r[0].body;
  const Eigen::Index n = state.range(0);
  Eigen::MatrixXd y = r[0].poses.topRows(1).replicate(n, 1);
  for (auto _ : state) benchmark::DoNotOptimize(b.decode_positions(y).data());
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_DecodePositions)->Arg(1)->Arg(1000);

void BM_AngularError(benchmark::State& state) {
  const auto files = bandai2_files();
  if (files.empty()) return state.SkipWithError("no data");
  const std::vector<MotionFile> mf = {load_motion_file(files.front())};
  const std::vector<Recording> r = make_recordings(mf, FoldOptions{});
  const Eigen::MatrixXd y = r[0].poses;
  const Eigen::MatrixXd y2 = y.array() + 0.01;
  for (auto _ : state) benchmark::DoNotOptimize(angular_error_deg(*r[0].body, y2, y).data());
  state.SetItemsProcessed(state.iterations() * y.rows());
}
BENCHMARK(BM_AngularError);

}  // namespace

BENCHMARK_MAIN();
