// Running an estimator over test sequences and scoring the result with the data side's
// metrics (data/metrics.hpp: e_ang over the BodyModel's joint set, e_dist over the joint set
// without the pelvis, root at the origin, heading removed).
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include <Eigen/Core>

#include "manitrack/data/contract.hpp"
#include "manitrack/engine/estimator.hpp"
#include "manitrack/evaluation/idle.hpp"
#include "manitrack/evaluation/scoreboard.hpp"

namespace manitrack::evaluation {

// Per-frame output of an estimator on one sequence.
struct SequenceEstimates {
  std::vector<int> activity;  // index into the estimator's activities(), -1 = none
  Eigen::MatrixXd poses;      // frames x d_y
  long long reinitialised = 0;
  double seconds = 0;         // wall time in Estimator::step (not in scoring)
};

// Resets the estimator with `seed` and steps it through every frame of `sequence`.
// `progress`, if set, is called every 64 frames and at the end with (frames done, total).
SequenceEstimates run_sequence(engine::Estimator& estimator, const data::TestSequence& sequence,
                               std::uint64_t seed,
                               const std::function<void(Eigen::Index, Eigen::Index)>& progress = {});

// Scores estimates against a sequence's ground truth. `estimator_activities` names the
// indices in `estimates.activity` (mapped onto `fold_activities` by name; an estimator
// activity absent from the fold throws). `standing_pose` is y0 for the idle frames (see
// idle.hpp). Throws manitrack::Error if sizes disagree or an estimate is not finite.
FrameScores score_sequence(const data::TestSequence& sequence, const SequenceEstimates& estimates,
                           const std::vector<std::string>& estimator_activities,
                           const std::vector<std::string>& fold_activities,
                           const Eigen::Ref<const Eigen::VectorXd>& standing_pose, const IdleOptions& idle);

// Per frame, e_ang (degrees) of the true pose to its recording's first and last frame and to
// y0: what mark_idle thresholds.
IdleDistances idle_distances(const data::TestSequence& sequence, const Eigen::Ref<const Eigen::VectorXd>& standing_pose);

// run_sequence + score_sequence for every test sequence of `fold`, added into one
// Scoreboard over fold.activities with the given merged groups. Sequence k is run with seed
// `seed + k`, so a fold's result is deterministic for a seed.
Scoreboard score_fold(const data::Fold& fold, engine::Estimator& estimator,
                      const Eigen::Ref<const Eigen::VectorXd>& standing_pose, const IdleOptions& idle,
                      const std::vector<std::vector<std::string>>& merged_groups, std::uint64_t seed,
                      const std::function<void(Eigen::Index, Eigen::Index)>& progress = {});

}  // namespace manitrack::evaluation

namespace manitrack::evaluation {

// How the idle definition behaves on a fold, for choosing IdleOptions: per threshold (with
// the gate of `options`), the share of test frames that would be idle; and per recording
// the distance of its first and last frame to y0 (what the gate compares).
struct IdleStatistics {
  std::vector<double> thresholds_deg;
  std::vector<double> idle_fraction;      // per threshold
  Eigen::VectorXd first_frame_distance;   // per recording, degrees per joint, to y0
  Eigen::VectorXd last_frame_distance;
  Eigen::VectorXd min_distance;           // per recording: closest approach to y0
};
IdleStatistics idle_statistics(const data::Fold& fold, const Eigen::Ref<const Eigen::VectorXd>& standing_pose,
                               const std::vector<double>& thresholds_deg, const IdleOptions& options);

}  // namespace manitrack::evaluation
