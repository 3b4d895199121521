// Tracking throughput of a trained compound model (issue 5 point 7: bandai-10's 10
// activities, 400 particles, target >= 10,000 frames/s on one core).
//
//   MANITRACK_BENCH_MODEL=model.mtm build-*/bench/tracking/bench_tracking
//
// The model comes from manitrack-train (e.g. share/configs/default.ini on bandai-10/take-6).
// Observations are drawn along the model's own manifolds (f_x->s of prior samples of a
// randomly chosen activity, changing every 300 frames) plus 2 degrees of noise, so the filter
// sees a realistic stream with switches. Each benchmark iteration is one frame.
// BM_Track/<n>/<G>: n particles, switch_grid G; the other [tracker] keys as stored in the model. BM_TrackExact: the regressors and prior with evaluation = exact
// (the accuracy reference for the grid approximations).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <memory>
#include <random>
#include <vector>

#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/engine/registry.hpp"
#include "manitrack/engine/sensor_fit_estimator.hpp"

using namespace manitrack;
using namespace manitrack::engine;

namespace {

const char* model_path() { return std::getenv("MANITRACK_BENCH_MODEL"); }
// A model trained with d_x = 3 for every activity (BM_Track3D), e.g.
//   manitrack-train --config share/configs/default.ini --split bandai-10/take-6 --set data.noise=true \
//       --set embedder.d_x=3 --out dx3.mtm
const char* model_path_3d() { return std::getenv("MANITRACK_BENCH_MODEL_3D"); }

struct Fixture {
  std::unique_ptr<CompoundEstimator> estimator;
  Eigen::MatrixXd stream;  // frames x d_s
};

Fixture make(const CompoundModel::ParameterOverrides& overrides, const char* path = model_path()) {
  Fixture f;
  const ModelFile file = read_model_file(path);
  const PluginRegistry registry;
  f.estimator = CompoundEstimator::load(file.estimator, registry, overrides);
  const CompoundModel& model = f.estimator->model();
  const Eigen::Index frames = 3000;
  f.stream.resize(frames, model.sensor_dim);
  Rng rng(42);
  std::normal_distribution<double> noise(0.0, 2.0);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(model.manifolds.size()) - 1);
  for (Eigen::Index start = 0; start < frames; start += 300) {
    const ActivityModel& a = model.manifolds[pick(rng)];
    const Eigen::Index n = std::min<Eigen::Index>(300, frames - start);
    Eigen::MatrixXd x(n, a.latent_dim);
    a.prior->sample(rng, x);
    // A slow path through the latent space instead of independent draws: cumulative mean.
    for (Eigen::Index i = 1; i < n; ++i) x.row(i) = 0.9 * x.row(i - 1) + 0.1 * x.row(i);
    f.stream.middleRows(start, n) = a.sensor_regressor->predict(x);
  }
  for (Eigen::Index i = 0; i < f.stream.size(); ++i) f.stream.data()[i] += noise(rng);
  // Warm-up: a loaded model builds its regression grids at their first query (3-D: seconds),
  // which must not be timed as the first frame (with a 3-D model that one frame outlasted the
  // benchmark's minimum time, so BM_Track3D reported one iteration).
  // An offline-only model (mode = offline stored, e.g. a readout history with future frames)
  // warms up on a recorded piece; only BM_TrackOffline runs it.
  if (f.estimator->causal()) {
    FrameEstimate est;
    f.estimator->reset(1);
    for (Eigen::Index t = 0; t < 30; ++t) f.estimator->step(f.stream.row(t).transpose(), est);
  } else {
    std::vector<FrameEstimate> out;
    f.estimator->estimate_sequence(f.stream.topRows(30), 1, out);
  }
  return f;
}

// Skips the benchmark with a message when no model file is named.
bool have_model(benchmark::State& state) {
  if (model_path()) return true;
  state.SkipWithError("set MANITRACK_BENCH_MODEL to a model file written by manitrack-train");
  return false;
}

// warm_frames: frames stepped before the timed ones (not timed), e.g. so that a 3-D
// switch_grid table, filled as the particles visit it, is measured in its steady state.
void run(benchmark::State& state, Fixture& f, Eigen::Index warm_frames = 0) {
  FrameEstimate est;
  f.estimator->reset(1);
  Eigen::Index t = 0;
  for (; t < warm_frames; ++t) f.estimator->step(f.stream.row(t % f.stream.rows()).transpose(), est);
  t %= f.stream.rows();
  for (auto _ : state) {
    f.estimator->step(f.stream.row(t).transpose(), est);
    benchmark::DoNotOptimize(est.pose.data());
    if (++t == f.stream.rows()) t = 0;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

// The model as stored, loaded once for every benchmark that does not override its plugins.
Fixture& stock() {
  static Fixture f = make({});
  return f;
}

// Runs `f` with tracker options `o` (an option the model cannot serve skips the benchmark with
// its message), then restores the options it had.
void run_with(benchmark::State& state, Fixture& f, const TrackerOptions& o, Eigen::Index warm_frames = 0) {
  const TrackerOptions stored = f.estimator->options();
  try {
    f.estimator->set_options(o);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  run(state, f, warm_frames);
  f.estimator->set_options(stored);
}

void BM_Track(benchmark::State& state) {
  if (!have_model(state)) return;
  TrackerOptions o = stock().estimator->options();
  o.particles = static_cast<int>(state.range(0));
  o.switch_grid = static_cast<int>(state.range(1));
  run_with(state, stock(), o);
}
// Args: particles, [tracker] switch_grid (0 = exact switching prior per particle). Registered (so
// run) before the 3-D benchmarks: after them, with the 3-D model and its tables in the process, the
// same binary measured BM_Track/400/64 about 30 % slower (123-128 µs against 91-97 µs alone).
BENCHMARK(BM_Track)
    ->Args({100, 64})
    ->Args({400, 0})
    ->Args({400, 64})
    ->Args({1600, 64})
    ->Unit(benchmark::kMicrosecond);

// d_x = 3 (issue 14): the model of MANITRACK_BENCH_MODEL_3D with its stored [tracker] options and
// 400 particles; gaussian_kde's evaluation = auto gives each prior a 3-D grid, switch_grid a
// G x G x G table per manifold, filled as the particles visit it.
Fixture* fixture_3d(benchmark::State& state) {
  if (!model_path_3d()) {
    state.SkipWithError("set MANITRACK_BENCH_MODEL_3D to a model trained with embedder.d_x=3");
    return nullptr;
  }
  static Fixture f = make({}, model_path_3d());
  state.counters["latent_dim"] = static_cast<double>(f.estimator->model().max_latent_dim());
  state.counters["activities"] = static_cast<double>(f.estimator->model().manifolds.size());
  return &f;
}
// BM_Track3D/<G>: switch_grid G (0 = exact switching prior), timed after one untimed pass over
// the 3,000-frame stream (the steady state; BM_Track3DFirstPass times that pass).
void BM_Track3D(benchmark::State& state) {
  Fixture* f = fixture_3d(state);
  if (!f) return;
  TrackerOptions o = f->estimator->options();
  o.particles = 400;
  o.switch_grid = static_cast<int>(state.range(0));
  run_with(state, *f, o, f->stream.rows());
}
BENCHMARK(BM_Track3D)->Arg(0)->Arg(64)->Unit(benchmark::kMicrosecond);

// The first pass over the stream with a new filter (switch_grid 64), per frame: the 3-D table's
// nodes are evaluated as the particles first reach them (a far-field pose regression each).
void BM_Track3DFirstPass(benchmark::State& state) {
  Fixture* f = fixture_3d(state);
  if (!f) return;
  const TrackerOptions stored = f->estimator->options();
  TrackerOptions o = stored;
  o.particles = 400;
  o.switch_grid = 64;
  FrameEstimate est;
  for (auto _ : state) {
    state.PauseTiming();
    f->estimator->set_options(o);  // a new filter: an empty table
    f->estimator->reset(1);
    state.ResumeTiming();
    for (Eigen::Index t = 0; t < f->stream.rows(); ++t) f->estimator->step(f->stream.row(t).transpose(), est);
    benchmark::DoNotOptimize(est.pose.data());
  }
  f->estimator->set_options(stored);
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * f->stream.rows()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Track3DFirstPass)->Unit(benchmark::kMillisecond)->Iterations(1);


// The cost of the pose output: BM_TrackPoseEstimate/<k>, 400 particles, switch_grid 64,
// [tracker] pose_estimate = latent (0), readout (1), readout_mixture (2), readout_bayes (3).
// 1-3 need a model trained with a [pose_readout] (3: with [train] readout_bandwidth = pooled).
void BM_TrackPoseEstimate(benchmark::State& state) {
  if (!have_model(state)) return;
  static const char* const names[] = {"latent", "readout", "readout_mixture", "readout_bayes"};
  TrackerOptions o = stock().estimator->options();
  o.particles = 400;
  o.switch_grid = 64;
  using P = TrackerOptions::PoseEstimate;
  static const P estimates[] = {P::Latent, P::Readout, P::ReadoutMixture, P::ReadoutBayes};
  o.pose_estimate = estimates[state.range(0)];
  state.SetLabel(names[state.range(0)]);
  run_with(state, stock(), o);
}
BENCHMARK(BM_TrackPoseEstimate)->DenseRange(0, 3)->Unit(benchmark::kMicrosecond);

// readout_bayes at readout_prior_blend = <arg>/100 (one grouped kernel sum over every
// activity's frames whatever the blend; the weights change, the neighbours do not).
void BM_TrackReadoutBayes(benchmark::State& state) {
  if (!have_model(state)) return;
  TrackerOptions o = stock().estimator->options();
  o.particles = 400;
  o.switch_grid = 64;
  o.pose_estimate = TrackerOptions::PoseEstimate::ReadoutBayes;
  o.readout_prior_blend = static_cast<double>(state.range(0)) / 100.0;
  run_with(state, stock(), o);
}
BENCHMARK(BM_TrackReadoutBayes)->Arg(0)->Arg(60)->Arg(100)->Unit(benchmark::kMicrosecond);

// The default tracker with the pooled readout's kernels cut at <arg>/10 h instead of the
// stored truncation_radius (speed side of the accuracy trade measured with tracker-ablation).
void BM_TrackPooledRadius(benchmark::State& state) {
  if (!have_model(state)) return;
  const std::string r = std::to_string(static_cast<double>(state.range(0)) / 10.0);
  Fixture f = make({{"pooled_readout", {{"truncation_radius", r}}}});
  TrackerOptions o = f.estimator->options();
  o.particles = 400;
  o.switch_grid = 64;
  run_with(state, f, o);
}
BENCHMARK(BM_TrackPooledRadius)->Arg(30)->Arg(35)->Arg(40)->Unit(benchmark::kMicrosecond);

// The pooled readout alone (one predict_grouped per frame, equal group weights).
void BM_PooledReadout(benchmark::State& state) {
  if (!have_model(state)) return;
  Fixture& f = stock();
  const Regressor* pooled = f.estimator->model().pooled_readout.get();
  if (!pooled) {
    state.SkipWithError("the model has no pooled readout ([train] readout_bandwidth = pooled)");
    return;
  }
  const Eigen::VectorXd c = Eigen::VectorXd::Ones(pooled->group_count());
  Eigen::MatrixXd y(1, pooled->output_dim());
  // The readout's input: the stream seen through its observation history ([s_t, s_t-4, ...]).
  const Eigen::MatrixXd z = f.estimator->model().readout_history.features(f.stream);
  Eigen::Index t = 0;
  for (auto _ : state) {
    pooled->predict_grouped(z.row(t), c, y);
    benchmark::DoNotOptimize(y.data());
    if (++t == f.stream.rows()) t = 0;
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PooledReadout)->Unit(benchmark::kMicrosecond);

// The activity decision: BM_TrackActivityModel/0 = the particles' vote, /1 = the activity HMM
// (needs readout_bayes; its evidence comes from the same pooled kernel sum as the pose).
void BM_TrackActivityModel(benchmark::State& state) {
  if (!have_model(state)) return;
  TrackerOptions o = stock().estimator->options();
  o.pose_estimate = TrackerOptions::PoseEstimate::ReadoutBayes;
  o.activity_model = state.range(0) ? TrackerOptions::ActivityModel::Hmm : TrackerOptions::ActivityModel::Particles;
  state.SetLabel(state.range(0) ? "hmm" : "particles");
  run_with(state, stock(), o);
}
BENCHMARK(BM_TrackActivityModel)->DenseRange(0, 1)->Unit(benchmark::kMicrosecond);

// activity_model = bank (a particle filter per activity, 400 particles = 40 per activity for
// bandai-10, its predictive likelihoods as the HMM's evidence; readout_bayes pose with the HMM
// posterior). BM_TrackBank/0: the bank's evidence alone (hmm_evidence_weight = 0: one grouped
// kernel sum per frame, as the particles' vote), /1: plus the density evidence (the per-activity
// kernel sums of activity_model = hmm), /2: bank.ini's bank (docs/results.md section 14:
// bank_likelihood = update, bank_mixing = imm, bank_evidence_weight = 0.3, sensor_std_floor = 6).
// Compare with BM_TrackActivityModel in the same run.
void BM_TrackBank(benchmark::State& state) {
  if (!have_model(state)) return;
  TrackerOptions o = stock().estimator->options();
  o.particles = 400;
  o.pose_estimate = TrackerOptions::PoseEstimate::ReadoutBayes;
  o.activity_model = TrackerOptions::ActivityModel::Bank;
  o.bank_evidence_weight = state.range(0) == 2 ? 0.3 : 1.0;
  o.hmm_evidence_weight = state.range(0) == 1 ? 0.2 : 0.0;
  o.bank_mixing = state.range(0) == 2 ? TrackerOptions::BankMixing::Imm : TrackerOptions::BankMixing::Fixed;
  o.bank_likelihood = state.range(0) == 2 ? TrackerOptions::BankLikelihood::Update : TrackerOptions::BankLikelihood::Sensor;
  if (state.range(0) == 2) o.sensor_std_floor = 6;
  static const char* const labels[] = {"bank", "bank+density", "bank.ini bank"};
  state.SetLabel(labels[state.range(0)]);
  run_with(state, stock(), o);
}
BENCHMARK(BM_TrackBank)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);

// [tracker] mode = offline on a recorded sequence of <arg> frames (the filter, then the
// forward-backward activity HMM and the two-way pose smoothing); time per frame.
void BM_TrackOffline(benchmark::State& state) {
  if (!have_model(state)) return;
  Fixture& f = stock();
  const TrackerOptions stored = f.estimator->options();
  TrackerOptions o = stored;
  o.mode = TrackerOptions::Mode::Offline;
  f.estimator->set_options(o);
  const Eigen::Index n = std::min<Eigen::Index>(state.range(0), f.stream.rows());
  std::vector<FrameEstimate> out;
  for (auto _ : state) {
    f.estimator->estimate_sequence(f.stream.topRows(n), 1, out);
    benchmark::DoNotOptimize(out.back().pose.data());
  }
  f.estimator->set_options(stored);
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * n), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_TrackOffline)->Arg(1500)->Unit(benchmark::kMillisecond);

// The model file as manitrack-track runs it (take_estimator: the stored [tracker] options and the
// [sensor_fit] wrapper when the config has one; compare with BM_TrackActivityModel / BM_TrackOffline
// in the same run for what the fit costs). /0: online, frame by frame (causal models only); /1: a
// recorded sequence of 1500 frames at once (estimate_sequence); time per frame in both.
void BM_TrackModelFile(benchmark::State& state) {
  if (!have_model(state)) return;
  static std::unique_ptr<Estimator> est = [] {
    register_compound_methods();
    ModelFile file = read_model_file(model_path());
    static const PluginRegistry registry;
    std::unique_ptr<Estimator> e = take_estimator(file, registry);
    // Warm-up as make() does (lazily built regression grids are not the per-frame cost).
    std::vector<FrameEstimate> out;
    e->estimate_sequence(stock().stream.topRows(30), 1, out);
    return e;
  }();
  const Fixture& f = stock();  // the same synthetic stream
  state.SetLabel(dynamic_cast<const SensorFitEstimator*>(est.get()) ? "with [sensor_fit]" : "no [sensor_fit]");
  if (state.range(0) == 0) {
    if (!est->causal()) {
      state.SkipWithError("an offline-only model: see BM_TrackModelFile/1");
      return;
    }
    FrameEstimate out;
    est->reset(1);
    Eigen::Index t = 0;
    for (auto _ : state) {
      est->step(f.stream.row(t).transpose(), out);
      benchmark::DoNotOptimize(out.pose.data());
      if (++t == f.stream.rows()) t = 0;
    }
    state.SetItemsProcessed(state.iterations());
    state.counters["frames/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
    return;
  }
  const Eigen::Index n = std::min<Eigen::Index>(1500, f.stream.rows());
  std::vector<FrameEstimate> out;
  for (auto _ : state) {
    est->estimate_sequence(f.stream.topRows(n), 1, out);
    benchmark::DoNotOptimize(out.back().pose.data());
  }
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * n), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_TrackModelFile)->DenseRange(0, 1)->Unit(benchmark::kMicrosecond);

void BM_TrackExact(benchmark::State& state) {
  if (!have_model(state)) return;
  static Fixture f = make({{"pose_regressor", {{"evaluation", "exact"}}},
                           {"sensor_regressor", {{"evaluation", "exact"}}},
                           {"prior", {{"evaluation", "exact"}}}});
  TrackerOptions o = f.estimator->options();
  o.particles = 400;
  run_with(state, f, o);
}
BENCHMARK(BM_TrackExact)->Unit(benchmark::kMicrosecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
