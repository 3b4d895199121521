// Scoring of per-frame estimates the way the paper's section 3 does: Table 1 per activity
// (e_ang in degrees per joint, e_dist in mm per joint), the activity classification rate on
// all frames and on non-idle frames, the confusion matrix, and the same rates with groups of
// activities merged into one class (walk / walk-turn-left / walk-turn-right: heading is not
// observable from pitch and roll, so those three are one class to a sensor-only tracker).
//
// A Scoreboard only accumulates counts and sums, so scoring several test sequences, or
// several folds, is just adding them: every mean it reports is frame-weighted over whatever
// was added. The one exception is Summary::e_ang_activity_mean / e_dist_activity_mean, the
// unweighted mean of the per-activity rows, which is how the paper's overall figures
// (6.23 deg, 45.2 mm) are formed: they are the plain means of its ten Table 1 rows.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace manitrack::evaluation {

using CountMatrix = Eigen::Matrix<long long, Eigen::Dynamic, Eigen::Dynamic>;

// Activities that are scored as one class by the merged rates.
struct ClassGroups {
  std::vector<int> class_of;             // per activity index: its class index
  std::vector<std::string> class_names;  // per class: "walk+walk-turn-left+walk-turn-right" or the activity

  // Every activity is its own class except those listed together in one group. Names in
  // `groups` that are not among `activities` are ignored (a split may lack some), a group
  // with fewer than two present members changes nothing. An activity in two groups throws
  // manitrack::Error.
  static ClassGroups from(const std::vector<std::string>& activities,
                          const std::vector<std::vector<std::string>>& groups);
};

// The groups the evaluation merges by default: {walk, walk-turn-left, walk-turn-right}.
std::vector<std::vector<std::string>> default_merged_groups();

// Per-frame results of one test sequence, the input of Scoreboard::add.
struct FrameScores {
  std::vector<int> true_activity;       // per frame, index into the activity list
  std::vector<int> estimated_activity;  // per frame, index or -1 (the estimator gave none)
  Eigen::VectorXd e_ang;                // per frame, degrees per joint (finite)
  Eigen::VectorXd e_dist;               // per frame, mm per joint (finite)
  std::vector<char> idle;               // per frame, 1 = idle (left out of the non-idle rates)
  long long reinitialised = 0;          // frames on which the estimator re-initialised
  double seconds = 0;                   // wall time the estimator spent on these frames
};

// One row of Table 1.
struct ActivityScore {
  std::string activity;
  long long frames = 0;          // all frames whose true activity is this one
  long long nonidle_frames = 0;  // of which not idle
  double e_ang = 0;              // mean over all frames (idle included), deg per joint; NaN if no frames
  double e_dist = 0;             // mean over all frames, mm per joint; NaN if no frames
  double class_all = 0;          // fraction of all frames classified as this activity
  double class_nonidle = 0;      // same on non-idle frames (the paper's rate)
  double merged_all = 0;         // fraction classified into this activity's merged class
  double merged_nonidle = 0;
};

struct Summary {
  long long frames = 0;
  long long nonidle_frames = 0;
  double e_ang = 0;                // frame-weighted mean over all frames
  double e_dist = 0;
  double e_ang_activity_mean = 0;  // unweighted mean of the activity rows (the paper's "overall")
  double e_dist_activity_mean = 0;
  double class_all = 0;            // frame-weighted rates
  double class_nonidle = 0;
  double merged_all = 0;
  double merged_nonidle = 0;
  long long reinitialised = 0;
  double seconds = 0;
  double frames_per_second = 0;    // frames / seconds (0 when no time was recorded)
};

class Scoreboard {
 public:
  Scoreboard() = default;
  Scoreboard(std::vector<std::string> activities, ClassGroups groups);

  // Adds one test sequence. Throws manitrack::Error (naming the frame) when the vectors
  // differ in length, an activity index is out of range or an error is not finite.
  void add(const FrameScores& frames);
  // Adds everything another scoreboard holds (e.g. another fold); the activity lists must
  // be equal.
  void add(const Scoreboard& other);

  const std::vector<std::string>& activities() const { return activities_; }
  const ClassGroups& groups() const { return groups_; }
  std::vector<ActivityScore> per_activity() const;
  Summary summary() const;

  // Confusion matrices: rows = true activity, columns = estimated activity, one extra
  // last column counting frames without an estimate. The non-idle one is the paper's.
  const CountMatrix& confusion_all() const { return confusion_all_; }
  const CountMatrix& confusion_nonidle() const { return confusion_nonidle_; }
  // The non-idle confusion with rows and columns summed over merged classes.
  CountMatrix merged_confusion_nonidle() const;

 private:
  std::vector<std::string> activities_;
  ClassGroups groups_;
  CountMatrix confusion_all_;
  CountMatrix confusion_nonidle_;
  Eigen::VectorXd sum_e_ang_;   // per true activity
  Eigen::VectorXd sum_e_dist_;
  long long reinitialised_ = 0;
  double seconds_ = 0;
};

}  // namespace manitrack::evaluation
