// Frame-by-frame baselines that the compound tracker is compared with (issue 5 point 4).
// Both are engine::Estimators in the method table (call register_baseline_methods() once):
//
// nearest_neighbour   The training frame whose sensor vector is closest to the observed one
//                     (exact search, Euclidean over the present coordinates, NaN entries left
//                     out: see SensorIndex) gives the pose and the activity. No parameters.
//                     confidence = 1. Training frames with any missing sensor value are not
//                     indexed.
//
// direct_regression   Pose = Nadaraya-Watson regression sensors -> pose (the registry's
//                     `nadaraya_watson` plugin by default, with its defaults except
//                     bandwidth_mode = scalar: one leave-one-out bandwidth for all sensor
//                     angles, measured better than per-dimension LOO on bandai-10, see
//                     docs/results.md). Activity = that of the nearest
//                     training frame (as nearest_neighbour), so its classification equals
//                     nearest_neighbour's and the comparison isolates the pose estimate.
//                     A query with missing values is regressed by a second regressor of the
//                     same plugin and parameters fitted on the present columns only (fitted
//                     once per dropout pattern and cached: a product Gaussian kernel then
//                     marginalises the missing coordinates out, as it should).
//                     Config, section [direct_regression] (optional; every key but these two
//                     is passed to the regressor plugin as its parameter):
//                       regressor = nadaraya_watson   plugin name (any Regressor)
//                       activity  = nearest           how the activity is chosen (only choice now)
//
// Neither has a latent space: FrameEstimate::latent is empty.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "manitrack/baselines/sensor_index.hpp"
#include "manitrack/engine/estimator.hpp"
#include "manitrack/sdk/plugin.hpp"

namespace manitrack::baselines {

// Adds nearest_neighbour and direct_regression to the method table (idempotent).
void register_baseline_methods();

// The training frames of a TrainingSet stacked in recording order.
struct StackedFrames {
  SensorIndex::RowMatrix sensors;  // N x d_s, rows with a missing value removed
  Eigen::MatrixXd poses;           // N x d_y
  Eigen::VectorXi activity;        // N, index into the activity list
  Eigen::Index dropped = 0;        // training frames left out for a missing sensor value
};
StackedFrames stack_frames(const engine::TrainingSet& set);

class NearestNeighbour final : public engine::Estimator {
 public:
  static constexpr const char* kName = "nearest_neighbour";
  static constexpr int kStateVersion = 1;

  NearestNeighbour(std::vector<std::string> activities, std::vector<std::string> sensor_columns,
                   StackedFrames frames);
  static std::unique_ptr<NearestNeighbour> train(const engine::TrainingSet& set);
  static std::unique_ptr<NearestNeighbour> load(const StateArchive& archive);

  std::string method() const override { return kName; }
  const std::vector<std::string>& activities() const override { return activities_; }
  Eigen::Index sensor_dim() const override { return index_.dim(); }
  Eigen::Index pose_dim() const override { return poses_.cols(); }
  void reset(std::uint64_t) override {}
  void step(const Eigen::Ref<const Eigen::VectorXd>& s, engine::FrameEstimate& out) override;
  void save(StateArchive& archive) const override;

  const SensorIndex& index() const { return index_; }
  const std::vector<std::string>& sensor_columns() const { return sensor_columns_; }

 private:
  std::vector<std::string> activities_;
  std::vector<std::string> sensor_columns_;
  SensorIndex index_;
  Eigen::MatrixXd poses_;
  Eigen::VectorXi activity_;
};

class DirectRegression final : public engine::Estimator {
 public:
  static constexpr const char* kName = "direct_regression";
  static constexpr int kStateVersion = 1;

  // What the regressor is: a plugin name and its given parameters (defaults filled by the
  // registry), so that load() and the per-dropout-pattern regressors can make the same one.
  struct RegressorChoice {
    std::string plugin = "nadaraya_watson";
    std::map<std::string, std::string> parameters;
  };
  // Reads [direct_regression] (absent = defaults: plugin nadaraya_watson, bandwidth_mode =
  // scalar). Throws naming file:line on a bad `activity`.
  static RegressorChoice choice_from(const engine::Config& config);

  // Fits the regressor on every distinct sensor vector of the training frames with complete
  // sensors. `registry` must outlive the estimator: a query with a new dropout pattern
  // creates (and fits) another regressor through it.
  static std::unique_ptr<DirectRegression> train(const engine::TrainingSet& set, const RegressorChoice& choice,
                                                 const engine::PluginRegistry& registry, std::ostream* log = nullptr);
  // Restores a saved estimator; `registry` must outlive it, as for train().
  static std::unique_ptr<DirectRegression> load(const StateArchive& archive,
                                                const engine::PluginRegistry& registry);

  std::string method() const override { return kName; }
  const std::vector<std::string>& activities() const override { return activities_; }
  Eigen::Index sensor_dim() const override { return index_->dim(); }
  Eigen::Index pose_dim() const override { return poses_.cols(); }
  void reset(std::uint64_t) override {}
  void step(const Eigen::Ref<const Eigen::VectorXd>& s, engine::FrameEstimate& out) override;
  void save(StateArchive& archive) const override;

  const Regressor& regressor() const { return *regressor_; }
  const RegressorChoice& choice() const { return choice_; }

 private:
  DirectRegression() = default;
  std::shared_ptr<Regressor> make_regressor(const std::string& context) const;
  const Regressor& regressor_for(std::uint64_t mask) const;

  std::vector<std::string> activities_;
  std::vector<std::string> sensor_columns_;
  RegressorChoice choice_;
  const engine::PluginRegistry* registry_ = nullptr;  // for the per-dropout regressors
  std::unique_ptr<SensorIndex> index_;
  Eigen::MatrixXd poses_;
  Eigen::VectorXi activity_;
  std::shared_ptr<Regressor> regressor_;
  std::uint64_t full_mask_ = 0;
  mutable std::mutex mutex_;
  mutable std::map<std::uint64_t, std::shared_ptr<Regressor>> partial_;
  Eigen::MatrixXd query_, prediction_;  // 1-row buffers reused by step()
};

}  // namespace manitrack::baselines
