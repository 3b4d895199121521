#include "manitrack/evaluation/evaluate.hpp"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <exception>
#include <mutex>
#include <ostream>
#include <sstream>
#include <thread>

#include <filesystem>

#include "manitrack/engine/compound_model.hpp"
#include "manitrack/engine/estimator.hpp"
#include "manitrack/engine/sensor_fit_estimator.hpp"
#include "manitrack/engine/session.hpp"
#include "manitrack/engine/train.hpp"
#include "manitrack/evaluation/run.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::evaluation {
namespace {

namespace fs = std::filesystem;

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Serialises log lines from several fold workers.
class Log {
 public:
  Log(std::ostream* out, bool progress) : out_(out), progress_(progress) {}
  void line(const std::string& text) {
    if (!out_) return;
    std::lock_guard<std::mutex> lock(mutex_);
    *out_ << (progress_ ? "\r\x1b[K" : "") << text << "\n" << std::flush;
  }
  void progress(const std::string& text) {
    if (!out_ || !progress_) return;
    std::lock_guard<std::mutex> lock(mutex_);
    *out_ << "\r\x1b[K" << text << std::flush;
  }

 private:
  std::ostream* out_;
  bool progress_;
  std::mutex mutex_;
};

std::string format_seconds(double s) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.1f s", s);
  return buffer;
}

}  // namespace

MethodSpec resolve_method(const std::string& item, const engine::Config& base_config, const std::string& configs_dir,
                          const std::vector<std::string>& overrides) {
  MethodSpec spec;
  spec.label = item;
  std::string path;
  if (item.size() > 4 && item.compare(item.size() - 4, 4, ".ini") == 0) {
    path = item;
    spec.label = fs::path(item).stem().string();
  } else if (!configs_dir.empty() && fs::exists(fs::path(configs_dir) / (item + ".ini"))) {
    path = (fs::path(configs_dir) / (item + ".ini")).string();
  }
  if (!path.empty()) {
    spec.config = engine::load_config(path, overrides);
    spec.config_path = path;
    spec.method = engine::model_method(spec.config);
    engine::find_method(spec.method);  // throws with the registered names
    return spec;
  }
  const std::vector<std::string> names = engine::method_names();
  if (std::find(names.begin(), names.end(), item) == names.end()) {
    std::string listed;
    for (const auto& n : names) listed += (listed.empty() ? "" : ", ") + n;
    std::string configs;
    if (!configs_dir.empty() && fs::is_directory(configs_dir))
      for (auto it = fs::directory_iterator(configs_dir); it != fs::directory_iterator(); ++it)
        if (it->path().extension() == ".ini") configs += (configs.empty() ? "" : ", ") + it->path().stem().string();
    throw Error("--methods: '" + item + "' is neither a config (" + (configs.empty() ? "none" : configs) + " in " +
                configs_dir + ", or a path ending in .ini) nor a method (" + listed + ").");
  }
  spec.method = item;
  spec.config = base_config;
  return spec;
}

std::vector<std::string> expand_folds(const std::string& split) {
  std::vector<std::string> folds;
  std::stringstream items(split);
  for (std::string item; std::getline(items, item, ',');) {
    if (item.empty()) continue;
    const std::vector<std::string> splits = data::list_splits();
    if (std::find(splits.begin(), splits.end(), item) != splits.end()) {
      for (const auto& f : data::list_folds(item)) folds.push_back(f);
    } else {
      folds.push_back(item);  // a fold name; load_fold reports an unknown one
    }
  }
  if (folds.empty()) throw Error("--split: no fold named in '" + split + "'.");
  return folds;
}

Report evaluate(const std::vector<MethodSpec>& methods, const EvaluateOptions& options,
                const engine::PluginRegistry& registry) {
  if (methods.empty()) throw Error("evaluation: no methods to evaluate.");
  for (std::size_t i = 0; i < methods.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (methods[i].label == methods[j].label)
        throw Error("evaluation: method label '" + methods[i].label + "' appears twice in --methods.");

  Report report;
  report.split = options.split;
  report.sensors = options.sensors_label;
  report.command = options.command;
  report.idle = options.idle;
  // Columns: every method on the plain test data, then every method per dropout scenario.
  const std::size_t scenarios = options.dropouts.size();
  for (std::size_t j = 0; j <= scenarios; ++j)
    for (const MethodSpec& m : methods) {
      MethodScores scores;
      scores.label = j == 0 ? m.label : m.label + " | " + options.dropouts[j - 1].label;
      scores.method = m.method;
      scores.config = m.config_path;
      scores.folds.resize(options.folds.size());
      report.methods.push_back(std::move(scores));
    }
  const int width = data::observation_width(options.fold_options.observation);

  Log log(options.log, options.progress && options.jobs <= 1);
  std::atomic<std::size_t> next_fold{0};
  std::mutex error_mutex;
  std::exception_ptr first_error;

  const auto run_fold = [&](std::size_t f) {
    const std::string& fold_name = options.folds[f];
    auto start = std::chrono::steady_clock::now();
    log.progress(fold_name + ": loading");
    const data::Fold fold = data::load_fold(fold_name, options.fold_options);
    Eigen::Index test_frames = 0;
    for (const auto& s : fold.test) test_frames += s.frames.poses.rows();
    engine::StandingPoseOptions standing;
    standing.activities = options.standing_activities;
    standing.lead_frames = options.standing_lead_frames;
    const engine::StandingPoseResult y0 = engine::standing_pose(fold.train, standing);
    log.line(fold_name + ": " + std::to_string(fold.train.size()) + " training recordings, " +
             std::to_string(fold.test.size()) + " test sequences (" + std::to_string(test_frames) +
             " frames), y0 from " + std::to_string(y0.used.size()) + " clips, loaded in " +
             format_seconds(seconds_since(start)));
    const engine::TrainingSet set = engine::TrainingSet::from_fold(fold);
    // The test sequences of each dropout scenario (training data stay complete).
    std::vector<data::Fold> dropped(scenarios);
    for (std::size_t j = 0; j < scenarios; ++j) {
      dropped[j].name = fold.name;
      dropped[j].activities = fold.activities;
      dropped[j].test = fold.test;
      for (std::size_t k = 0; k < dropped[j].test.size(); ++k)
        data::apply_dropout(dropped[j].test[k].frames.sensors, options.dropouts[j], options.sensor_names, width, k);
    }

    for (std::size_t m = 0; m < methods.size(); ++m) {
      const MethodSpec& spec = methods[m];
      const std::string tag = fold_name + " " + spec.label;
      log.progress(tag + ": training");
      start = std::chrono::steady_clock::now();
      // The method's own training summary is collected and printed as one block, so lines of
      // folds trained in parallel do not interleave.
      std::ostringstream train_log;
      const engine::TrainContext ctx{spec.config, registry, &train_log, false};
      std::unique_ptr<engine::Estimator> estimator;
      try {
        estimator = engine::find_method(spec.method).train(set, ctx);
        // [sensor_fit] is the engine's, around whichever method was trained (as a model file
        // loads it).
        const engine::SensorSetup sensors = engine::sensor_setup(fold.train.front(), options.fold_options);
        estimator = engine::with_sensor_fit(std::move(estimator), engine::SensorFitOptions::from(spec.config),
                                            set.recordings.front().body, sensors.sensors, sensors.observation);
      } catch (const Error& e) {
        // Several columns and folds run in one process: say which one failed.
        throw Error(tag + ": training failed: " + e.what());
      }
      const double train_seconds = seconds_since(start);
      std::string summary = train_log.str();
      while (!summary.empty() && summary.back() == '\n') summary.pop_back();
      if (!summary.empty()) log.line(tag + " training:\n  " + [&] {
        std::string indented;
        for (char c : summary) indented += c == '\n' ? std::string("\n  ") : std::string(1, c);
        return indented;
      }());
      Scoreboard board = score_fold(fold, *estimator, y0.pose, options.idle, options.merged_groups, options.seed,
                                    [&](Eigen::Index done, Eigen::Index total) {
                                      log.progress(tag + ": test frame " + std::to_string(done) + "/" +
                                                   std::to_string(total));
                                    });
      const auto summary_line = [&](const Scoreboard& b, const char* prefix) {
        const Summary s = b.summary();
        char line[256];
        std::snprintf(line, sizeof line,
                      "%s%lld frames at %.0f frames/s: e_ang %.2f deg, e_dist %.1f mm, "
                      "class. non-idle %.1f%% (merged %.1f%%)",
                      prefix, s.frames, s.frames_per_second, s.e_ang, s.e_dist, 100 * s.class_nonidle,
                      100 * s.merged_nonidle);
        return std::string(line);
      };
      log.line(tag + ": trained in " + format_seconds(train_seconds) + "; " + summary_line(board, ""));
      report.methods[m].folds[f] = FoldScores{fold_name, std::move(board), train_seconds};
      for (std::size_t j = 0; j < scenarios; ++j) {
        const std::string dtag = tag + " | " + options.dropouts[j].label;
        Scoreboard dboard = score_fold(dropped[j], *estimator, y0.pose, options.idle, options.merged_groups,
                                       options.seed, [&](Eigen::Index done, Eigen::Index total) {
                                         log.progress(dtag + ": test frame " + std::to_string(done) + "/" +
                                                      std::to_string(total));
                                       });
        log.line(dtag + ": " + summary_line(dboard, ""));
        report.methods[(j + 1) * methods.size() + m].folds[f] = FoldScores{fold_name, std::move(dboard), train_seconds};
      }
    }
  };

  const auto worker = [&]() {
    for (;;) {
      const std::size_t f = next_fold++;
      if (f >= options.folds.size()) return;
      {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (first_error) return;
      }
      try {
        run_fold(f);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!first_error) first_error = std::current_exception();
      }
    }
  };
  const int jobs = std::max(1, std::min<int>(options.jobs, static_cast<int>(options.folds.size())));
  if (jobs == 1) {
    worker();
  } else {
    std::vector<std::thread> threads;
    for (int j = 0; j < jobs; ++j) threads.emplace_back(worker);
    for (auto& t : threads) t.join();
  }
  if (first_error) std::rethrow_exception(first_error);
  return report;
}

std::vector<std::string> fold_sensor_names(const data::FoldOptions& options, const std::string& source) {
  const std::vector<data::SensorSpec>& specs =
      options.sensors.empty() ? data::skeleton_profile(source).sensors : options.sensors;
  std::vector<std::string> names;
  for (const auto& s : specs) names.push_back(s.name);
  return names;
}

}  // namespace manitrack::evaluation
