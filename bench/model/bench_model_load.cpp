// Model loading (issue 12 point 6: the default bandai-10 model loads in <= 0.3 s).
//
//   MANITRACK_BENCH_MODEL=model.mtm build/bench/model/bench_model_load
//
// The model comes from manitrack-train (e.g. share/configs/default.ini on bandai-10/take-6,
// as bench/tracking). Each iteration repeats one step of what manitrack-track does before its
// first frame:
//   BM_ReadModelFile    read + check + parse the file (read_model_file)
//   BM_LoadEstimator    restore the estimator from the parsed file, which is kept
//                       (load_estimator: creates the plugins through the registry, loads their
//                       states; the stored matrices are copied once more)
//   BM_LoadModel        from the file name to a ready estimator as manitrack-track does it
//                       (read_model_file + take_estimator, which moves the state into the plugins)
// The registry (finding and opening the plugin libraries) is made once, outside the loop.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <memory>

#include "manitrack/baselines/baselines.hpp"
#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/engine/registry.hpp"

using namespace manitrack;
using namespace manitrack::engine;

namespace {

const char* model_path() { return std::getenv("MANITRACK_BENCH_MODEL"); }

bool have_model(benchmark::State& state) {
  if (model_path()) return true;
  state.SkipWithError("set MANITRACK_BENCH_MODEL to a model file written by manitrack-train");
  return false;
}

const PluginRegistry& registry() {
  static const PluginRegistry r;
  return r;
}

void register_methods() {
  static const bool done = [] {
    register_compound_methods();
    baselines::register_baseline_methods();
    return true;
  }();
  (void)done;
}

void BM_ReadModelFile(benchmark::State& state) {
  if (!have_model(state)) return;
  for (auto _ : state) {
    ModelFile file = read_model_file(model_path());
    benchmark::DoNotOptimize(file.estimator.entries().size());
  }
}
BENCHMARK(BM_ReadModelFile)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_LoadEstimator(benchmark::State& state) {
  if (!have_model(state)) return;
  register_methods();
  const ModelFile file = read_model_file(model_path());
  for (auto _ : state) {
    std::unique_ptr<Estimator> estimator = load_estimator(file, registry());
    benchmark::DoNotOptimize(estimator.get());
  }
}
BENCHMARK(BM_LoadEstimator)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_LoadModel(benchmark::State& state) {
  if (!have_model(state)) return;
  register_methods();
  (void)registry();
  for (auto _ : state) {
    ModelFile file = read_model_file(model_path());
    std::unique_ptr<Estimator> estimator = take_estimator(file, registry());
    benchmark::DoNotOptimize(estimator.get());
  }
}
BENCHMARK(BM_LoadModel)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
