// An evaluation report: several methods (trackers, baselines, configs) scored on the same folds,
// and its writers. The formats are documented in docs/evaluation.md:
//   table.md        Markdown: summary, Table 1 per activity, per-fold rows, confusion matrices
//   activities.csv  one row per (method, fold, activity), plus fold "all" and activity "all" rows
//   confusion.csv   one row per (method, true activity, estimated activity), all folds summed
//   report.json     everything above in one object (NaN written as null)
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "manitrack/evaluation/idle.hpp"
#include "manitrack/evaluation/scoreboard.hpp"

namespace manitrack::evaluation {

struct FoldScores {
  std::string fold;          // e.g. "bandai-10/take-6"
  Scoreboard scores;         // every test sequence of the fold
  double train_seconds = 0;  // time to train the method on the fold's training part
};

struct MethodScores {
  std::string label;   // column label, unique in a report ("paper", "nearest_neighbour", ...)
  std::string method;  // the estimator's method() ("compound", "nearest_neighbour", ...)
  std::string config;  // config file it came from, if any
  std::vector<FoldScores> folds;

  // All folds added together (frame-weighted). Throws if there are no folds.
  Scoreboard total() const;
};

struct Report {
  std::string split;    // what was evaluated, e.g. "bandai-10/take" or "bandai-10/take-6"
  std::string sensors;  // "noisy" or "clean" (with the seed, if any)
  std::string command;  // the command line that produced it, quoted in every output
  IdleOptions idle;
  std::vector<MethodScores> methods;
};

void write_markdown(const Report& report, std::ostream& out);
void write_activities_csv(const Report& report, std::ostream& out);
void write_confusion_csv(const Report& report, std::ostream& out);
void write_json(const Report& report, std::ostream& out);
// A few lines for the terminal: per method frames, e_ang, e_dist, classification rates.
void write_brief(const Report& report, std::ostream& out);

// Writes table.md, activities.csv, confusion.csv and report.json into `directory` (created if
// missing). Each file is written to a temporary name and renamed, so an interrupted run never
// leaves a half-written table. Throws manitrack::Error naming the file on failure.
void write_report_files(const Report& report, const std::string& directory);

}  // namespace manitrack::evaluation
