// Model loading (issue 12 point 6: the default bandai-10 model loads in <= 0.3 s).
//
//   MANITRACK_BENCH_MODEL=model.mtm build/bench/model/bench_model_load
//
// The model comes from manitrack-train (e.g. share/configs/default.ini on bandai-10/take-6,
// as bench/tracking). Two kinds of figure:
//
// COLD (the goal figure): the first load in a fresh process, what manitrack-track prints as
// "model loaded in ... s".
//   BM_LoadModelCold    each iteration starts a new process (this executable again, with
//                       --load-once) that runs app::open_model once, as manitrack-track does
//                       (read the file, open the registry and its plugin libraries, restore
//                       the estimator), and sends its load_seconds and the page faults taken
//                       during the load back through a pipe; the iteration time is that
//                       load_seconds (manual time), so process start-up is not counted.
//                       Counters: cpu_ms (CPU time of the load: user + system, near the
//                       wall time on a quiet host, since the load runs on one thread),
//                       page_faults (minor + major) and rss_mb (peak resident size of the
//                       child after the load).
// A fresh process has no memory to reuse: every page the load writes is a first-touch page
// fault (~12 us each on the development VM), which the warm figures below never pay.
//
// WARM (the steps of a load in a process that has loaded the model before: one untimed load
// first, then glibc reuses the freed memory, so the pages are already mapped and these show
// the computing alone):
//   BM_ReadModelFile    read + check + parse the file (read_model_file)
//   BM_LoadEstimator    restore the estimator from the parsed file, which is kept
//                       (load_estimator: creates the plugins through the registry, loads their
//                       states; the stored matrices are copied once more)
//   BM_LoadModel        from the file name to a ready estimator as manitrack-track does it
//                       (read_model_file + take_estimator, which moves the state into the plugins)
// For the warm ones the registry (finding and opening the plugin libraries) is made once,
// outside the loop.
#include <benchmark/benchmark.h>

#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "manitrack/app/startup.hpp"
#include "manitrack/baselines/baselines.hpp"
#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/engine/registry.hpp"

extern char** environ;

using namespace manitrack;
using namespace manitrack::engine;

namespace {

constexpr const char* kLoadOnce = "--load-once";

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

long faults_so_far() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt + u.ru_majflt;
}

double cpu_seconds_so_far() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// The child of BM_LoadModelCold: one load as manitrack-track does it; prints
// "<load_seconds> <CPU seconds> <page faults> <peak RSS in kB>" of the load on stdout.
int load_once(const char* path) {
  try {
    const long faults_before = faults_so_far();
    const double cpu_before = cpu_seconds_so_far();
    app::ModelSession session = app::open_model(path, {}, {}, nullptr);
    const double cpu = cpu_seconds_so_far() - cpu_before;
    const long faults = faults_so_far() - faults_before;
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    std::printf("%.9f %.6f %ld %ld\n", session.load_seconds, cpu, faults, u.ru_maxrss);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}

struct ColdLoad {
  double seconds = 0, cpu_seconds = 0;
  long faults = 0, max_rss_kb = 0;
};

// Runs this executable with --load-once and reads its one line back; empty message = success.
std::string run_cold_child(const char* path, ColdLoad& out) {
  int fds[2];
  if (pipe(fds) != 0) return std::string("pipe: ") + std::strerror(errno);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, fds[0]);
  std::string self = "/proc/self/exe", flag = kLoadOnce, model = path;
  char* argv[] = {self.data(), flag.data(), model.data(), nullptr};
  pid_t pid = 0;
  const int err = posix_spawn(&pid, "/proc/self/exe", &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  close(fds[1]);
  if (err != 0) {
    close(fds[0]);
    return std::string("posix_spawn: ") + std::strerror(err);
  }
  std::string text;
  char buf[256];
  for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) != 0;) {
    if (n > 0) text.append(buf, static_cast<std::size_t>(n));
    else if (errno != EINTR) break;
  }
  close(fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) return "the loader process failed (its message is above)";
  if (std::sscanf(text.c_str(), "%lf %lf %ld %ld", &out.seconds, &out.cpu_seconds, &out.faults, &out.max_rss_kb) != 4)
    return "the loader process printed '" + text + "', expected '<seconds> <CPU seconds> <faults> <kB>'";
  return {};
}

void BM_LoadModelCold(benchmark::State& state) {
  if (!have_model(state)) return;
  double faults = 0, rss_kb = 0, cpu = 0;
  for (auto _ : state) {
    ColdLoad load;
    if (std::string problem = run_cold_child(model_path(), load); !problem.empty()) {
      state.SkipWithError(problem.c_str());
      return;
    }
    state.SetIterationTime(load.seconds);
    faults += static_cast<double>(load.faults);
    cpu += load.cpu_seconds;
    rss_kb += static_cast<double>(load.max_rss_kb);
  }
  state.counters["page_faults"] = benchmark::Counter(faults, benchmark::Counter::kAvgIterations);
  state.counters["cpu_ms"] = benchmark::Counter(1e3 * cpu, benchmark::Counter::kAvgIterations);
  state.counters["rss_mb"] = benchmark::Counter(rss_kb / 1024.0, benchmark::Counter::kAvgIterations);
}
// A few fresh processes; the median of the repetitions is the figure to quote.
BENCHMARK(BM_LoadModelCold)->Unit(benchmark::kMillisecond)->UseManualTime()->Iterations(1)->Repetitions(5);

void BM_ReadModelFile(benchmark::State& state) {
  if (!have_model(state)) return;
  (void)read_model_file(model_path());  // warm-up, untimed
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
  (void)load_estimator(file, registry());  // warm-up, untimed
  for (auto _ : state) {
    std::unique_ptr<Estimator> estimator = load_estimator(file, registry());
    benchmark::DoNotOptimize(estimator.get());
  }
}
BENCHMARK(BM_LoadEstimator)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_LoadModel(benchmark::State& state) {
  if (!have_model(state)) return;
  register_methods();
  {  // warm-up, untimed
    ModelFile file = read_model_file(model_path());
    (void)take_estimator(file, registry());
  }
  for (auto _ : state) {
    ModelFile file = read_model_file(model_path());
    std::unique_ptr<Estimator> estimator = take_estimator(file, registry());
    benchmark::DoNotOptimize(estimator.get());
  }
}
BENCHMARK(BM_LoadModel)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  if (argc == 3 && std::strcmp(argv[1], kLoadOnce) == 0) return load_once(argv[2]);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
