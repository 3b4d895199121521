// The compound motion model (docs/method.md "Learning"): one low-dimensional manifold per
// activity with its mappings, prior and dynamics, plus the switching prior that lets the
// tracker move between manifolds near the standing pose.
//
// Per activity α the model holds
//   embedder          Y^α → X^α (training only; kept for reports and the model file)
//   pose_regressor    f^α_{x→y}: latent → pose vector y
//   sensor_regressor  f^α_{x→s}: latent → sensor observation s
//   prior             p^α_pose(x), a density on the latent space
//   dynamics          the within-activity step x_{t-1} → x_t
//   pose_readout      optional f^α_{(x,s)→y}: latent AND observation → pose, trained on
//                     [X^α S^α] → Y^α. The 2-D manifold cannot carry every pose detail the six
//                     sensors see; the tracker can read the pose out from its latent estimate
//                     together with the current observation ([tracker] pose_estimate = readout).
// and the diagonal covariances Σ^α_x (of X^α), Σ^α_s (of S^α, and of the sensor
// regressor's training residual S^α - f^α_{x→s}(X^α)), Σ^α_y (of Y^α). The tracker chooses
// which Σ_s it uses ([tracker] sensor_covariance), so one trained model serves both the
// literal and the tuned tracker.
//
// The switching prior p^α_switch(x) = N(f^α_{x→y}(x); y0, Σ^α_y) + p_k is evaluated by the
// tracker from f_{x→y}; the model supplies y0 (standing_pose()) and Σ^α_y.
#pragma once

#include "manitrack/data/history.hpp"

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/data/contract.hpp"
#include "manitrack/sdk/archive.hpp"
#include "manitrack/sdk/plugin.hpp"

namespace manitrack::engine {

class PluginRegistry;

// Which plugin fills one role of one activity, as the config chose it.
struct ComponentRecord {
  std::string role;        // "embedder", "pose_regressor", "sensor_regressor", "prior", "dynamics", "pose_readout"
  std::string plugin;      // plugin name
  std::string version;     // plugin version when trained
  std::map<std::string, std::string> parameters;  // resolved parameters given to the factory
};

struct ActivityModel {
  std::string name;
  Eigen::Index frames = 0;     // training frames
  Eigen::Index latent_dim = 0; // d_x of this manifold

  std::shared_ptr<Embedder> embedder;
  std::shared_ptr<Regressor> pose_regressor;
  std::shared_ptr<Regressor> sensor_regressor;
  std::shared_ptr<Prior> prior;
  std::shared_ptr<Dynamics> dynamics;
  std::shared_ptr<Regressor> pose_readout;  // null unless the config chose one
  // Latent columns the pose_readout reads before the d_s observation columns: latent_dim for
  // [x s] inputs, 0 for s alone (derived from the fitted readout's input dimension).
  Eigen::Index readout_latent_dim(Eigen::Index sensor_dim) const {
    return pose_readout ? pose_readout->input_dim() - sensor_dim : 0;
  }
  std::vector<ComponentRecord> components;  // the five roles in the order above, then pose_readout if any

  Eigen::VectorXd var_x;           // diagonal of Σ^α_x: variance of X^α per latent dim
  Eigen::VectorXd var_s_data;      // diagonal of Σ^α_s as in docs/method.md "Covariances": variance of S^α per column
  Eigen::VectorXd var_s_residual;  // variance of S^α - f_{x→s}(X^α) per column
  Eigen::VectorXd var_y;           // diagonal of Σ^α_y: variance of Y^α per column

  // The training embedding (frames x d_x) and per-row activity index of the source
  // recording. Used by the global manifold (activity of the nearest training frame) and
  // by reports; small (2 numbers per frame).
  Eigen::MatrixXd latent_train;
  Eigen::VectorXi activity_train;

  std::string embedding_report;  // the embedder's own report (e.g. graph connectivity), if it keeps one
};

// The switching prior's distance tables that the tracker tabulates from f_x->y on a G x G
// latent grid (ParticleFilter::tabulate_switching, [tracker] switch_grid), kept with the model
// and in its file: evaluating f_x->y on the grid is most of the work of restoring a model
// otherwise (it needs every pose regressor's own grid). A table is found only for the same
// manifold, G and inverse variances bit for bit, so a reloaded model gives the estimates of
// the one in memory; anything else is tabulated afresh (and kept). Thread-safe.
class SwitchingTables {
 public:
  struct Table {
    int manifold = 0;
    int grid = 0;              // G
    Eigen::VectorXd inv_var;   // the per-dimension weights of the distance (d_y)
    Eigen::MatrixXd table;     // G x G
  };
  bool find(int manifold, int grid, const Eigen::ArrayXd& inv_var, Eigen::MatrixXd& table) const;
  void add(Table table);
  std::vector<Table> tables() const;

 private:
  mutable std::mutex mutex_;
  std::vector<Table> tables_;
};

struct CompoundModel {
  std::vector<std::string> activities;      // the reported activity names (index = activity id)
  std::vector<ActivityModel> manifolds;     // one per activity; ONE for the global manifold
  bool global_manifold = false;             // manifolds[0] covers every activity
  std::vector<std::string> sensor_columns;  // names of the d_s sensor columns
  Eigen::Index pose_dim = 0;                // d_y
  Eigen::Index sensor_dim = 0;              // d_s
  Eigen::VectorXd standing_pose;            // y0, d_y entries
  // Optional ([train] readout_bandwidth = pooled): the pooled readout, one grouped regression
  // (Regressor::fit_grouped) from the observation to the pose over every activity's training
  // frames, grouped by activity, with the bandwidth every pose_readout shares. With group
  // weights c_α, predict_grouped gives Σ_i c_α(i) K(s - s_i) y_i / Σ_i c_α(i) K(s - s_i)
  // = Σ_α c_α q_α(s) readout_α(s) / Σ_α c_α q_α(s), q_α(s) = Σ_{i∈α} K_i / Σ_i K_i the pooled
  // activity density: the tracker weights the activities by its posterior in one pass
  // (pose_estimate = readout_bayes); equal weights give the pooled sensor -> pose regression.
  std::shared_ptr<Regressor> pooled_readout;
  ComponentRecord pooled_readout_record;
  // The pooled readout's input: the observation history ([train] readout_history; "0" = s_t).
  data::ObservationHistory readout_history;
  // [train] sensor_readout = true: the pooled readout's outputs are [y, s_t], the pose and then
  // the current reading (sensor_dim columns): with uniform activity weights the tail is the
  // kernel regression of the calibrated training readings at the observation feature, what a
  // calibrated sensor reads there, the reference of [tracker] self_calibration = readout. The
  // same kernel sums serve both, so the reference costs the accumulation of d_s more columns.
  bool pooled_sensor_outputs = false;
  // Columns of the pooled readout's output: pose_dim (+ sensor_dim with pooled_sensor_outputs).
  Eigen::Index pooled_output_dim() const { return pose_dim + (pooled_sensor_outputs ? sensor_dim : 0); }
  // Training rows of each group of the pooled readout (its kernel mass / rows is the group's
  // kernel density, the activity evidence of [tracker] activity_model = hmm without an
  // evidence_density).
  Eigen::VectorXd pooled_group_rows;
  // Optional ([train] evidence_history): a density-only grouped kernel sum over the same training
  // frames on another observation history (e.g. [s_t, d8]), grouped by activity like the pooled
  // readout. Its kernel mass per activity / evidence_group_rows is the density evidence of
  // [tracker] activity_model = hmm / bank in place of the pooled readout's, so the activity reads
  // the motion while the pose is read out of readout_history's feature. Its output is one
  // constant column (only predict_group_sums' masses are used), or s_t with
  // evidence_sensor_outputs.
  std::shared_ptr<Regressor> evidence_density;
  ComponentRecord evidence_density_record;
  data::ObservationHistory evidence_history;
  Eigen::VectorXd evidence_group_rows;
  // [train] evidence_sensor_readout: its outputs are s_t (sensor_dim columns), not the constant.
  bool evidence_sensor_outputs = false;
  // Optional ([train] readout_product): the readout product, the pooled readout's kernel times
  // exp(-|e_q - e_i|^2 / 2 h^2), h = readout_product_bandwidth, where e is the part of the
  // evidence_history feature after readout_history's (e.g. the direction d8), summed per group
  // in the pooled readout's own search (SDK capability ReweightedGroupSums): every readout row
  // counts, at the cost of one more distance per row found. Column i of
  // readout_product_features is e of the pooled readout's row i in its fit order (a column per
  // row: one row's values are contiguous; NaN where that row's evidence feature was incomplete:
  // it then drops out of the product); readout_product_group_rows counts the rows that stay.
  // (The pooled readout keeps one of training rows with the same feature and activity, e.g. a
  // held pose: the product keeps that row's direction.) The items read the evidence history's
  // observation (with [tracker] evidence_calibration = own, the evidence's offsets; a direction
  // does not move with a constant offset).
  // Read by [tracker] pose_kernel = product, and as the activity's density when
  // evidence_product ([train] evidence_kernel = product: evidence_density is then empty).
  Eigen::MatrixXd readout_product_features;  // extra dims x pooled readout rows (empty = none)
  double readout_product_bandwidth = 0;
  Eigen::VectorXd readout_product_group_rows;
  bool evidence_product = false;
  bool has_readout_product() const { return readout_product_features.size() > 0; }
  // Whether the activity evidence has its own density (either kind).
  bool has_evidence_density() const { return evidence_density != nullptr || evidence_product; }
  // Tables of the switching prior made by trackers of this model (saved with it; shared by
  // copies of the model). Not restored when a load overrides the pose_regressor's parameters.
  std::shared_ptr<SwitchingTables> switching_tables = std::make_shared<SwitchingTables>();

  Eigen::Index max_latent_dim() const;
  // Whether every manifold has a pose_readout.
  bool has_pose_readout() const;
  // Stores everything (plugins through put_nested under "manifold.<i>.<role>").
  void save(StateArchive& archive) const;
  // Restores a model saved by save(): creates each plugin through the registry and loads its
  // state. Throws manitrack::Error naming the activity, role and plugin when a plugin is
  // missing, has another major version, or its state does not load.
  // `overrides` (role -> parameter -> value, e.g. {"pose_regressor", {{"evaluation", "exact"}}})
  // replace stored construction parameters for every activity: evaluation-time options such as
  // the regressors' `evaluation` can be changed on a trained model to measure their cost.
  using ParameterOverrides = std::map<std::string, std::map<std::string, std::string>>;
  // The archive is taken by value: each plugin's entries are moved out of it (take_nested), so a
  // caller that passes an rvalue has no matrix copied before the plugins' own load().
  static CompoundModel load(StateArchive archive, const PluginRegistry& registry,
                            const ParameterOverrides& overrides = {});
};

// y0, the standing pose: the mean of the first `lead_frames` frames of every recording that
// STARTS standing. A recording starts standing when its mean frame-to-frame pose change over
// those frames is at most `max_lead_speed_ratio` times the median of that figure over all
// recordings (bandai-10's walk clips start mid-stride and move several times faster than a
// standing lead-in; docs/method.md "The standing pose y0 and the switching prior"). When `activities` is not empty,
// only recordings of those activities are used instead of the automatic test. Used by the
// switching prior and by the evaluator's idle-frame detection, so both agree on y0.
struct StandingPoseOptions {
  int lead_frames = 10;               // frames at the start of a clip that define its lead-in
  double max_lead_speed_ratio = 2.0;  // see above; raise if too many clips are rejected
  std::vector<std::string> activities;  // explicit list of activities that start standing
};
struct StandingPoseResult {
  Eigen::VectorXd pose;                   // y0
  std::vector<std::string> used, rejected;  // recording names
};
StandingPoseResult standing_pose(const std::vector<data::Recording>& recordings,
                                 const StandingPoseOptions& options = {});

}  // namespace manitrack::engine
