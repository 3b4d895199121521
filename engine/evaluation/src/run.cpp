#include "manitrack/evaluation/run.hpp"

#include <algorithm>
#include <chrono>
#include <string>

#include "manitrack/data/metrics.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::evaluation {

SequenceEstimates run_sequence(engine::Estimator& estimator, const data::TestSequence& sequence,
                               std::uint64_t seed, const std::function<void(Eigen::Index, Eigen::Index)>& progress) {
  const Eigen::MatrixXd& sensors = sequence.frames.sensors;
  const Eigen::Index n = sensors.rows();
  if (sensors.cols() != estimator.sensor_dim())
    throw Error("evaluation: test sequence '" + sequence.frames.name + "' has " + std::to_string(sensors.cols()) +
                " sensor columns but method '" + estimator.method() + "' was trained on " +
                std::to_string(estimator.sensor_dim()) + ".");
  SequenceEstimates out;
  out.activity.resize(static_cast<std::size_t>(n));
  out.poses.resize(n, estimator.pose_dim());
  if (!estimator.causal()) {  // offline: the whole sequence at once
    std::vector<engine::FrameEstimate> all;
    const auto start = std::chrono::steady_clock::now();
    estimator.estimate_sequence(sensors, seed, all);
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (static_cast<Eigen::Index>(all.size()) != n)
      throw Error("evaluation: method '" + estimator.method() + "' returned " + std::to_string(all.size()) +
                  " estimates for the " + std::to_string(n) + " frames of '" + sequence.frames.name + "'.");
    for (Eigen::Index t = 0; t < n; ++t) {
      const engine::FrameEstimate& e = all[static_cast<std::size_t>(t)];
      if (e.pose.size() != out.poses.cols())
        throw Error("evaluation: method '" + estimator.method() + "' returned a pose of " +
                    std::to_string(e.pose.size()) + " values at frame " + std::to_string(t) + ", expected " +
                    std::to_string(out.poses.cols()) + ".");
      out.activity[static_cast<std::size_t>(t)] = e.activity;
      out.poses.row(t) = e.pose.transpose();
      out.reinitialised += e.reinitialised ? 1 : 0;
    }
    if (progress) progress(n, n);
    return out;
  }
  estimator.reset(seed);
  engine::FrameEstimate estimate;
  Eigen::VectorXd s(sensors.cols());
  const auto start = std::chrono::steady_clock::now();
  for (Eigen::Index t = 0; t < n; ++t) {
    s = sensors.row(t).transpose();  // rows of a column-major matrix are strided: copy once
    estimator.step(s, estimate);
    if (estimate.pose.size() != out.poses.cols())
      throw Error("evaluation: method '" + estimator.method() + "' returned a pose of " +
                  std::to_string(estimate.pose.size()) + " values at frame " + std::to_string(t) + ", expected " +
                  std::to_string(out.poses.cols()) + ".");
    out.activity[static_cast<std::size_t>(t)] = estimate.activity;
    out.poses.row(t) = estimate.pose.transpose();
    out.reinitialised += estimate.reinitialised ? 1 : 0;
    if (progress && (t % 64 == 63)) progress(t + 1, n);
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (progress) progress(n, n);
  return out;
}

IdleDistances idle_distances(const data::TestSequence& sequence, const Eigen::Ref<const Eigen::VectorXd>& standing_pose) {
  const data::Recording& r = sequence.frames;
  if (!r.body) throw Error("evaluation: test sequence '" + r.name + "' has no body model to decode poses with.");
  if (standing_pose.size() != r.poses.cols())
    throw Error("evaluation: the standing pose has " + std::to_string(standing_pose.size()) +
                " values, the poses of '" + r.name + "' " + std::to_string(r.poses.cols()) + ".");
  const Eigen::Index n = r.poses.rows();
  Eigen::MatrixXd first(n, r.poses.cols()), last(n, r.poses.cols());
  for (std::size_t p = 0; p < sequence.starts.size(); ++p) {
    const Eigen::Index begin = sequence.starts[p];
    const Eigen::Index end = p + 1 < sequence.starts.size() ? sequence.starts[p + 1] : n;
    if (begin < 0 || end > n || end <= begin)
      throw Error("evaluation: test sequence '" + r.name + "' has bad recording starts (" + std::to_string(begin) +
                  ".." + std::to_string(end) + " of " + std::to_string(n) + " frames).");
    first.middleRows(begin, end - begin) = r.poses.row(begin).replicate(end - begin, 1);
    last.middleRows(begin, end - begin) = r.poses.row(end - 1).replicate(end - begin, 1);
  }
  IdleDistances d;
  d.to_first = data::angular_error_deg(*r.body, first, r.poses);
  d.to_last = data::angular_error_deg(*r.body, last, r.poses);
  d.to_standing = data::angular_error_deg(*r.body, standing_pose.transpose().replicate(n, 1), r.poses);
  return d;
}

FrameScores score_sequence(const data::TestSequence& sequence, const SequenceEstimates& estimates,
                           const std::vector<std::string>& estimator_activities,
                           const std::vector<std::string>& fold_activities,
                           const Eigen::Ref<const Eigen::VectorXd>& standing_pose, const IdleOptions& idle) {
  const data::Recording& r = sequence.frames;
  const Eigen::Index n = r.poses.rows();
  if (estimates.poses.rows() != n || static_cast<Eigen::Index>(estimates.activity.size()) != n ||
      static_cast<Eigen::Index>(sequence.activity.size()) != n)
    throw Error("evaluation: sequence '" + r.name + "' has " + std::to_string(n) + " frames but " +
                std::to_string(estimates.poses.rows()) + " estimated poses, " +
                std::to_string(estimates.activity.size()) + " estimated and " +
                std::to_string(sequence.activity.size()) + " true activity labels.");
  if (!r.body) throw Error("evaluation: test sequence '" + r.name + "' has no body model to decode poses with.");
  if (!estimates.poses.allFinite()) {
    Eigen::Index bad = 0;
    while (estimates.poses.row(bad).allFinite()) ++bad;
    throw Error("evaluation: the estimated pose of frame " + std::to_string(bad) + " of '" + r.name +
                "' is not finite (did every sensor value of that frame go missing?).");
  }

  // Estimator activity index -> fold activity index, by name.
  std::vector<int> to_fold(estimator_activities.size());
  for (std::size_t a = 0; a < estimator_activities.size(); ++a) {
    auto it = std::find(fold_activities.begin(), fold_activities.end(), estimator_activities[a]);
    if (it == fold_activities.end())
      throw Error("evaluation: the method reports activity '" + estimator_activities[a] +
                  "', which the test fold does not have; train and test on the same activity list.");
    to_fold[a] = static_cast<int>(it - fold_activities.begin());
  }

  FrameScores f;
  f.true_activity = sequence.activity;
  f.estimated_activity.resize(static_cast<std::size_t>(n));
  for (Eigen::Index t = 0; t < n; ++t) {
    const int a = estimates.activity[static_cast<std::size_t>(t)];
    if (a >= static_cast<int>(to_fold.size()))
      throw Error("evaluation: frame " + std::to_string(t) + " of '" + r.name + "' has activity index " +
                  std::to_string(a) + ", the method has " + std::to_string(to_fold.size()) + " activities.");
    f.estimated_activity[static_cast<std::size_t>(t)] = a < 0 ? -1 : to_fold[a];
  }
  f.e_ang = data::angular_error_deg(*r.body, estimates.poses, r.poses);
  f.e_dist = data::position_error_mm_from_pose(*r.body, estimates.poses, r.joint_positions);
  f.idle = mark_idle(idle_distances(sequence, standing_pose), sequence.starts, idle);
  f.reinitialised = estimates.reinitialised;
  f.seconds = estimates.seconds;
  return f;
}

Scoreboard score_fold(const data::Fold& fold, engine::Estimator& estimator,
                      const Eigen::Ref<const Eigen::VectorXd>& standing_pose, const IdleOptions& idle,
                      const std::vector<std::vector<std::string>>& merged_groups, std::uint64_t seed,
                      const std::function<void(Eigen::Index, Eigen::Index)>& progress) {
  Scoreboard board(fold.activities, ClassGroups::from(fold.activities, merged_groups));
  Eigen::Index total = 0, done = 0;
  for (const auto& seq : fold.test) total += seq.frames.poses.rows();
  for (std::size_t k = 0; k < fold.test.size(); ++k) {
    const data::TestSequence& seq = fold.test[k];
    std::function<void(Eigen::Index, Eigen::Index)> inner;
    if (progress) inner = [&](Eigen::Index i, Eigen::Index) { progress(done + i, total); };
    const SequenceEstimates est = run_sequence(estimator, seq, seed + k, inner);
    board.add(score_sequence(seq, est, estimator.activities(), fold.activities, standing_pose, idle));
    done += seq.frames.poses.rows();
  }
  return board;
}

}  // namespace manitrack::evaluation

namespace manitrack::evaluation {

IdleStatistics idle_statistics(const data::Fold& fold, const Eigen::Ref<const Eigen::VectorXd>& standing_pose,
                               const std::vector<double>& thresholds_deg, const IdleOptions& options) {
  IdleStatistics out;
  out.thresholds_deg = thresholds_deg;
  std::vector<long long> idle(thresholds_deg.size(), 0);
  long long frames = 0;
  std::vector<double> first, last, closest;
  for (const data::TestSequence& seq : fold.test) {
    const IdleDistances distances = idle_distances(seq, standing_pose);
    const Eigen::VectorXd& d = distances.to_standing;
    frames += d.size();
    for (std::size_t k = 0; k < thresholds_deg.size(); ++k) {
      IdleOptions o = options;
      o.threshold_deg = thresholds_deg[k];
      for (char c : mark_idle(distances, seq.starts, o)) idle[k] += c;
    }
    for (std::size_t p = 0; p < seq.starts.size(); ++p) {
      const Eigen::Index begin = seq.starts[p];
      const Eigen::Index end = p + 1 < seq.starts.size() ? seq.starts[p + 1] : d.size();
      if (end <= begin) continue;
      first.push_back(d[begin]);
      last.push_back(d[end - 1]);
      closest.push_back(d.segment(begin, end - begin).minCoeff());
    }
  }
  for (long long count : idle) out.idle_fraction.push_back(frames ? static_cast<double>(count) / frames : 0.0);
  out.first_frame_distance = Eigen::Map<Eigen::VectorXd>(first.data(), static_cast<Eigen::Index>(first.size()));
  out.last_frame_distance = Eigen::Map<Eigen::VectorXd>(last.data(), static_cast<Eigen::Index>(last.size()));
  out.min_distance = Eigen::Map<Eigen::VectorXd>(closest.data(), static_cast<Eigen::Index>(closest.size()));
  return out;
}

}  // namespace manitrack::evaluation
