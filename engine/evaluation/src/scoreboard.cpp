#include "manitrack/evaluation/scoreboard.hpp"

#include <cmath>
#include <limits>
#include <map>

#include "manitrack/sdk/error.hpp"

namespace manitrack::evaluation {
namespace {

double ratio(long long numerator, long long denominator) {
  return denominator > 0 ? static_cast<double>(numerator) / static_cast<double>(denominator)
                         : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

ClassGroups ClassGroups::from(const std::vector<std::string>& activities,
                              const std::vector<std::vector<std::string>>& groups) {
  std::map<std::string, int> index_of;
  for (std::size_t a = 0; a < activities.size(); ++a) index_of[activities[a]] = static_cast<int>(a);

  // group_of_activity[a] = index into `groups` of the (present, >= 2 members) group holding a.
  std::vector<int> group_of_activity(activities.size(), -1);
  for (std::size_t g = 0; g < groups.size(); ++g) {
    std::vector<int> present;
    for (const auto& name : groups[g]) {
      auto it = index_of.find(name);
      if (it != index_of.end()) present.push_back(it->second);
    }
    if (present.size() < 2) continue;
    for (int a : present) {
      if (group_of_activity[a] >= 0 && group_of_activity[a] != static_cast<int>(g))
        throw Error("evaluation: activity '" + activities[a] +
                    "' is listed in two merged class groups; each activity may be merged into one "
                    "class only.");
      group_of_activity[a] = static_cast<int>(g);
    }
  }

  ClassGroups out;
  out.class_of.assign(activities.size(), -1);
  std::map<int, int> class_of_group;
  for (std::size_t a = 0; a < activities.size(); ++a) {
    const int g = group_of_activity[a];
    if (g < 0) {
      out.class_of[a] = static_cast<int>(out.class_names.size());
      out.class_names.push_back(activities[a]);
      continue;
    }
    auto it = class_of_group.find(g);
    if (it != class_of_group.end()) {
      out.class_of[a] = it->second;
      continue;
    }
    std::string name;
    for (std::size_t b = 0; b < activities.size(); ++b)
      if (group_of_activity[b] == g) name += (name.empty() ? "" : "+") + activities[b];
    class_of_group[g] = static_cast<int>(out.class_names.size());
    out.class_of[a] = class_of_group[g];
    out.class_names.push_back(name);
  }
  return out;
}

std::vector<std::vector<std::string>> default_merged_groups() {
  return {{"walk", "walk-turn-left", "walk-turn-right"}};
}

Scoreboard::Scoreboard(std::vector<std::string> activities, ClassGroups groups)
    : activities_(std::move(activities)), groups_(std::move(groups)) {
  const Eigen::Index m = static_cast<Eigen::Index>(activities_.size());
  if (groups_.class_of.size() != activities_.size())
    throw Error("evaluation: the merged class groups were built for " +
                std::to_string(groups_.class_of.size()) + " activities but the scoreboard has " +
                std::to_string(m) + "; build them with ClassGroups::from on the same list.");
  confusion_all_ = CountMatrix::Zero(m, m + 1);
  confusion_nonidle_ = CountMatrix::Zero(m, m + 1);
  sum_e_ang_ = Eigen::VectorXd::Zero(m);
  sum_e_dist_ = Eigen::VectorXd::Zero(m);
}

void Scoreboard::add(const FrameScores& f) {
  const std::size_t n = f.true_activity.size();
  const long long m = static_cast<long long>(activities_.size());
  if (f.estimated_activity.size() != n || static_cast<std::size_t>(f.e_ang.size()) != n ||
      static_cast<std::size_t>(f.e_dist.size()) != n || f.idle.size() != n)
    throw Error("evaluation: per-frame scores disagree in length (true activity " +
                std::to_string(n) + ", estimated activity " +
                std::to_string(f.estimated_activity.size()) + ", e_ang " +
                std::to_string(f.e_ang.size()) + ", e_dist " + std::to_string(f.e_dist.size()) +
                ", idle " + std::to_string(f.idle.size()) + " frames); all must have one entry per frame.");
  for (std::size_t t = 0; t < n; ++t) {
    const int truth = f.true_activity[t];
    const int est = f.estimated_activity[t];
    if (truth < 0 || truth >= m)
      throw Error("evaluation: frame " + std::to_string(t) + " has true activity index " +
                  std::to_string(truth) + ", expected 0.." + std::to_string(m - 1) + ".");
    if (est < -1 || est >= m)
      throw Error("evaluation: frame " + std::to_string(t) + " has estimated activity index " +
                  std::to_string(est) + ", expected -1 (none) or 0.." + std::to_string(m - 1) + ".");
    if (!std::isfinite(f.e_ang[t]) || !std::isfinite(f.e_dist[t]))
      throw Error("evaluation: frame " + std::to_string(t) + " has a non-finite pose error (e_ang " +
                  std::to_string(f.e_ang[t]) + ", e_dist " + std::to_string(f.e_dist[t]) +
                  "); the estimator must give a finite pose on every frame.");
    const Eigen::Index column = est < 0 ? m : est;
    confusion_all_(truth, column) += 1;
    if (!f.idle[t]) confusion_nonidle_(truth, column) += 1;
    sum_e_ang_[truth] += f.e_ang[t];
    sum_e_dist_[truth] += f.e_dist[t];
  }
  reinitialised_ += f.reinitialised;
  seconds_ += f.seconds;
}

void Scoreboard::add(const Scoreboard& other) {
  if (other.activities_ != activities_)
    throw Error("evaluation: cannot add scores over a different activity list (" +
                std::to_string(other.activities_.size()) + " vs " +
                std::to_string(activities_.size()) + " activities, or another order).");
  confusion_all_ += other.confusion_all_;
  confusion_nonidle_ += other.confusion_nonidle_;
  sum_e_ang_ += other.sum_e_ang_;
  sum_e_dist_ += other.sum_e_dist_;
  reinitialised_ += other.reinitialised_;
  seconds_ += other.seconds_;
}

CountMatrix Scoreboard::merged_confusion_nonidle() const {
  const Eigen::Index c = static_cast<Eigen::Index>(groups_.class_names.size());
  const Eigen::Index m = static_cast<Eigen::Index>(activities_.size());
  CountMatrix merged = CountMatrix::Zero(c, c + 1);
  for (Eigen::Index i = 0; i < m; ++i)
    for (Eigen::Index j = 0; j <= m; ++j) {
      const Eigen::Index column = j == m ? c : groups_.class_of[j];
      merged(groups_.class_of[i], column) += confusion_nonidle_(i, j);
    }
  return merged;
}

std::vector<ActivityScore> Scoreboard::per_activity() const {
  const Eigen::Index m = static_cast<Eigen::Index>(activities_.size());
  std::vector<ActivityScore> rows(activities_.size());
  for (Eigen::Index a = 0; a < m; ++a) {
    ActivityScore& row = rows[a];
    row.activity = activities_[a];
    row.frames = confusion_all_.row(a).sum();
    row.nonidle_frames = confusion_nonidle_.row(a).sum();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    row.e_ang = row.frames > 0 ? sum_e_ang_[a] / row.frames : nan;
    row.e_dist = row.frames > 0 ? sum_e_dist_[a] / row.frames : nan;
    row.class_all = ratio(confusion_all_(a, a), row.frames);
    row.class_nonidle = ratio(confusion_nonidle_(a, a), row.nonidle_frames);
    long long merged_all = 0, merged_nonidle = 0;
    for (Eigen::Index b = 0; b < m; ++b)
      if (groups_.class_of[b] == groups_.class_of[a]) {
        merged_all += confusion_all_(a, b);
        merged_nonidle += confusion_nonidle_(a, b);
      }
    row.merged_all = ratio(merged_all, row.frames);
    row.merged_nonidle = ratio(merged_nonidle, row.nonidle_frames);
  }
  return rows;
}

Summary Scoreboard::summary() const {
  Summary s;
  const Eigen::Index m = static_cast<Eigen::Index>(activities_.size());
  s.frames = confusion_all_.sum();
  s.nonidle_frames = confusion_nonidle_.sum();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  s.e_ang = s.frames > 0 ? sum_e_ang_.sum() / s.frames : nan;
  s.e_dist = s.frames > 0 ? sum_e_dist_.sum() / s.frames : nan;

  long long correct_all = 0, correct_nonidle = 0, merged_all = 0, merged_nonidle = 0;
  for (Eigen::Index a = 0; a < m; ++a) {
    correct_all += confusion_all_(a, a);
    correct_nonidle += confusion_nonidle_(a, a);
    for (Eigen::Index b = 0; b < m; ++b)
      if (groups_.class_of[a] == groups_.class_of[b]) {
        merged_all += confusion_all_(a, b);
        merged_nonidle += confusion_nonidle_(a, b);
      }
  }
  s.class_all = ratio(correct_all, s.frames);
  s.class_nonidle = ratio(correct_nonidle, s.nonidle_frames);
  s.merged_all = ratio(merged_all, s.frames);
  s.merged_nonidle = ratio(merged_nonidle, s.nonidle_frames);

  // The paper's overall figure: plain mean of the rows that have frames.
  double sum_ang = 0, sum_dist = 0;
  int rows_with_frames = 0;
  for (const ActivityScore& row : per_activity())
    if (row.frames > 0) {
      sum_ang += row.e_ang;
      sum_dist += row.e_dist;
      ++rows_with_frames;
    }
  s.e_ang_activity_mean = rows_with_frames > 0 ? sum_ang / rows_with_frames : nan;
  s.e_dist_activity_mean = rows_with_frames > 0 ? sum_dist / rows_with_frames : nan;
  s.reinitialised = reinitialised_;
  s.seconds = seconds_;
  s.frames_per_second = seconds_ > 0 ? s.frames / seconds_ : 0.0;
  return s;
}

}  // namespace manitrack::evaluation
