// manitrack-evaluate --idle-report: how many test frames each idle threshold marks, and how
// far each recording's first / last frame is from the standing pose y0 (docs/evaluation.md
// "Idle frames"), to choose --idle-threshold and --idle-gate. No training.
#pragma once

#include <iosfwd>
#include <vector>

#include "manitrack/evaluation/evaluate.hpp"

namespace manitrack::evaluation {

// The thresholds (degrees per joint) the report lists.
const std::vector<double>& idle_report_thresholds();

// For every fold of options.folds: loads it (options.fold_options), computes y0 from its
// training recordings (options.standing_*), and writes the distances' quartiles and the idle
// share per threshold under options.idle's gate to `out`.
void write_idle_report(const EvaluateOptions& options, std::ostream& out);

}  // namespace manitrack::evaluation
