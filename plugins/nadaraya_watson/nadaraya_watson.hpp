// Gaussian-kernel Nadaraya-Watson regression (the paper's f_{x->y}, f_{x->s} and the
// direct sensors->pose baseline).
//
//   f(x) = sum_i k(x, x_i) z_i / sum_i k(x, x_i),
//   k(x, x_i) = exp(-1/2 sum_d (x_d - x_id)^2 / h_d^2)
//
// h_d is the standard deviation of the Gaussian kernel along input dimension d — the
// same convention as statsmodels' KernelReg `bw` (and scipy), so bandwidths compare
// one to one. In `scalar` mode every h_d is the same number.
//
// Bandwidth selection (inside fit):
//  * loo: minimise the leave-one-out squared error
//      CV(h) = 1/|S| sum_{j in S} || z_j - f_{-j}(x_j) ||^2
//    (f_{-j} omits training row j — or rows j-w..j+w with loo_exclude_window = w, for
//    time series whose adjacent rows are near copies; the squared norm sums over all
//    output columns, so outputs in larger units weigh more) over log h with NLopt
//    LN_BOBYQA in two stages: a common factor on Scott's bandwidths, then (per_dim,
//    d >= 2) every log h_d started from there. Bounds [h_scott/1000, 10 h_scott]; each
//    stage stops when a step changes every log h_d by less than 1e-3 (0.1 % of h) or the
//    relative change of CV is below 1e-9; both share `loo_max_evaluations` evaluations.
//    S is all rows, or a seeded random subset of `loo_max_points` rows; unless
//    evaluation = exact the kernel sums inside CV are truncated at radius
//    `truncation_radius` (in units of h) and found with a nanoflann kd-tree, so one
//    evaluation costs O(|S| * neighbours), never O(N^2).
//  * scott:     h_d = sigma_d N^(-1/(d+4))
//  * silverman: h_d = sigma_d (4/(d+2))^(1/(d+4)) N^(-1/(d+4))
//  * fixed:     h_d = `bandwidth`
//  (scalar mode uses sigma = sqrt(mean_d sigma_d^2) for the rules.)
// The chosen h is then multiplied by `bandwidth_scale`.
//
// Evaluation of f at a batch of queries (`auto`, the default: grid for input dimension
// <= 2 — the paper's latent spaces — unless grid_max_nodes cannot give one node per h,
// else truncated):
//  * exact:     dense sums over all N training rows (blocked; weights shifted by the
//               smallest distance per query so nothing underflows, which also gives
//               the correct far-field limit: the nearest rows dominate).
//  * truncated: only rows within radius r*h of the query (kd-tree on x/h, in float
//               coordinates rotated onto the principal axes; see Index in the .cpp). The
//               dropped weight per row is below exp(-r^2/2) of the nearest one. A
//               query with no row inside the radius uses weights shifted by its
//               nearest distance d_min and the rows with d^2 < d_min^2 + r^2 (the same
//               relative cut-off; the exact sum's far-field value).
//  * grid:      (input dimension <= 3) the numerator and denominator of f are
//               splatted once onto a regular grid over the training box (padded by
//               r*h) and interpolated multilinearly; queries outside the grid or in a
//               cell with a corner that no training row reaches use `truncated`.
//               Memory: nodes * (outputs + 1) * 4 bytes (float storage).
//
// Group-weighted prediction (fit_grouped / predict_grouped, see the SDK's Regressor): the
// kernel of row i is multiplied by c_g(i); the far-field rule and the truncation are the same.
//
// Fitted state (save/load): X, Z and h (and the groups of a grouped fit). The kd-tree and the grid are rebuilt
// deterministically on load (the grid when it is first queried: a restored model holds many
// regressions, and the tracker never queries some of them), so predictions after load are bit-identical. The
// evaluation options belong to the instance, not to the fitted state: an archive fitted
// with one evaluation mode may be loaded into an instance that uses another.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/sdk/capabilities.hpp"
#include "manitrack/sdk/options.hpp"
#include "manitrack/sdk/plugin.hpp"

namespace manitrack::plugins {

class NadarayaWatson final : public Regressor, public ReportsFit, public SharedBandwidth, public ReweightedGroupSums {
 public:
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  enum class BandwidthMode { Scalar, PerDim };
  enum class BandwidthRule { Loo, Scott, Silverman, Fixed };
  enum class Evaluation { Auto, Exact, Truncated, Grid };

  // Hyper-parameters; each is declared once in option_table() (name, doc, range or choices);
  // the member initialisers are the defaults.
  struct Options {
    BandwidthMode bandwidth_mode = BandwidthMode::PerDim;
    BandwidthRule bandwidth_rule = BandwidthRule::Loo;
    double bandwidth = 1.0;          // used only when bandwidth_rule = fixed; > 0
    double bandwidth_scale = 1.0;    // multiplier after selection; > 0
    std::int64_t loo_max_points = 2000;      // |S|; 0 = every row
    std::int64_t loo_exclude_window = 0;     // w: LOO leaves out rows j-w..j+w
    std::int64_t loo_max_evaluations = 200;  // NLopt maxeval
    Evaluation evaluation = Evaluation::Auto;  // grid for d <= 2, else truncated
    double truncation_radius = 4.0;  // r, in units of h; > 0
    double grid_nodes_per_bandwidth = 4.0;   // grid spacing = h / this (before the cap)
    std::int64_t grid_max_nodes = 65536;     // cap on the total number of grid nodes
    std::uint64_t seed = 0;          // seeds the LOO subset
  };

  // What fit() did, for reports.
  struct FitSummary {
    std::string rule;                 // "loo", "scott", ...
    Eigen::VectorXd start_bandwidth;  // rule-of-thumb start (Scott) for loo
    Eigen::VectorXd tuned_bandwidth;  // before bandwidth_scale
    double loo_error = 0.0;           // CV at tuned_bandwidth (loo only; on S)
    int evaluations = 0;              // CV evaluations (loo only)
    int nlopt_result = 0;             // nlopt::result code (loo only)
    std::int64_t loo_points = 0;      // |S|
    bool loo_at_lower_bound = false;  // some h_d ended at h_scott/1000: LOO wants a lookup
    std::int64_t grid_nodes = 0;      // nodes of the grid (evaluation = grid)
    // Nodes per h actually achieved (min over dimensions); below ~2 the cap on nodes
    // binds and most queries take the kd-tree path.
    double grid_nodes_per_bandwidth = 0.0;
    double seconds = 0.0;
  };

  static const OptionTable<Options>& option_table();
  static std::vector<ParameterSpec> parameters() { return option_table().specs(); }
  static Options options_from(const ParameterValues& values);

  explicit NadarayaWatson(const ParameterValues& values);
  explicit NadarayaWatson(Options options);
  ~NadarayaWatson() override;

  void fit(const MatrixRef& X, const MatrixRef& Z) override;
  void predict(const MatrixRef& Xq, Eigen::Ref<Eigen::MatrixXd> out) const override;
  // Grouped fit: the bandwidth is selected exactly as by fit() (groups play no part in it);
  // predict_grouped() weighs each row's kernel by its group's weight, with the evaluation in
  // use (grid mode answers grouped queries with the truncated sums).
  void fit_grouped(const MatrixRef& X, const MatrixRef& Z, const std::vector<int>& groups) override;
  void predict_grouped(const MatrixRef& Xq, const VectorRef& group_weights,
                       Eigen::Ref<Eigen::MatrixXd> out) const override;
  Eigen::Index group_count() const override { return group_count_; }
  // Per-group kernel masses and means (SDK ABI 3), with the evaluation in use (truncated sums
  // in truncated and grid mode: a group with no row inside the truncation radius has mass -inf).
  void predict_group_sums(const MatrixRef& Xq, Eigen::Ref<Eigen::MatrixXd> log_mass,
                          Eigen::Ref<Eigen::MatrixXd> means) const override;
  // ReweightedGroupSums: the searches of predict_group_sums (so the first sums are its sums),
  // collecting the rows, then both sums in one pass over them.
  void predict_group_sums_reweighted(const MatrixRef& xq, const RowLogWeights& row_log_weights,
                                     Eigen::Ref<Eigen::MatrixXd> log_mass, Eigen::Ref<Eigen::MatrixXd> means,
                                     Eigen::Ref<Eigen::MatrixXd> log_mass2, Eigen::Ref<Eigen::MatrixXd> means2,
                                     Columns columns, Columns columns2) const override;
  Eigen::Index training_rows() const override;
  using Regressor::predict;
  Eigen::Index input_dim() const override { return X_.cols(); }
  Eigen::Index output_dim() const override { return Z_.cols(); }

  void save(StateArchive& archive) const override;
  void load(const StateArchive& archive) override;

  // Leave-one-out squared error (as CV above, leaving out loo_exclude_window rows either
  // side) at bandwidth h (size input_dim) over the rows `rows` of the fitted data, with
  // exact or truncated kernel sums. Exposed so
  // that tools can measure what subsampling and truncation cost.
  double loo_error(const Eigen::VectorXd& h, const std::vector<Eigen::Index>& rows,
                   bool truncated) const;

  // ReportsFit: the rule and bandwidths of the last fit; fit_values() = "bandwidth" (in use) and
  // "tuned_bandwidth" (before bandwidth_scale).
  std::string fit_report() const override;
  std::vector<FitValue> fit_values() const override;
  // SharedBandwidth: bandwidth_mode = scalar selects one bandwidth; bandwidth_rule = fixed with
  // `bandwidth` imposes one.
  std::map<std::string, std::string> scalar_bandwidth_parameters() const override;
  std::map<std::string, std::string> fixed_bandwidth_parameters(double h) const override;
  std::optional<double> scalar_bandwidth() const override;

  const Options& options() const { return options_; }
  const FitSummary& fit_summary() const { return summary_; }
  // Per-dimension kernel standard deviations in use (after bandwidth_scale).
  const Eigen::VectorXd& bandwidth() const { return h_; }
  bool fitted() const { return X_.rows() > 0; }

  static constexpr const char* kName = "nadaraya_watson";
  static constexpr int kStateVersion = 1;

 private:
  struct Index;  // kd-tree on X / h
  struct Grid;   // splatted numerator/denominator

  // The evaluation mode in use for inputs of this dimension (resolves `auto`).
  Evaluation evaluation_for(Eigen::Index input_dim) const;
  void require_fitted(const char* what) const;
  // Dimensions of queries and output, finite queries; errors name `what`.
  void check_queries(const char* what, const MatrixRef& Xq, const Eigen::Ref<Eigen::MatrixXd>& out) const;
  void fit_impl(const MatrixRef& X, const MatrixRef& Z, const std::vector<int>& groups);
  void set_groups(const std::vector<int>& groups);
  // The kd-tree and the grid now (`eager`, after fit) or at their first use (after load: a
  // model restores many regressions that the tracker may never query, e.g. the pose
  // regressors when the switching prior is tabulated, the per-activity readouts when it reads
  // the pooled one; the structures are the same either way).
  void build_accelerators(bool eager);
  std::unique_ptr<Grid> make_grid(FitSummary* summary) const;
  const Grid* grid() const;    // builds it on first use (thread-safe); null if `auto` dropped it
  const Index* index() const;  // builds it on first use (thread-safe); null for evaluation = exact
  void predict_exact(const MatrixRef& Xq, Eigen::Ref<Eigen::MatrixXd> out) const;
  // group_weight (predict_grouped): one weight per group, else null.
  void predict_truncated(const MatrixRef& Xq, const std::vector<Eigen::Index>& rows,
                         Eigen::Ref<Eigen::MatrixXd> out, const double* group_weight = nullptr) const;
  void predict_grid(const MatrixRef& Xq, Eigen::Ref<Eigen::MatrixXd> out) const;
  Eigen::VectorXd select_bandwidth();

  Options options_;
  RowMatrix X_;        // N x d, training inputs (rows contiguous)
  RowMatrix Z_;        // N x d_out, training targets
  Eigen::VectorXd h_;  // d, kernel std per input dimension
  std::vector<int> groups_;      // fit_grouped: group of each training row (else empty)
  Eigen::Index group_count_ = 0;  // max label + 1
  mutable std::unique_ptr<Index> index_;             // built once, through index_once_
  mutable std::unique_ptr<std::once_flag> index_once_;
  mutable std::unique_ptr<Grid> grid_;             // built once, through grid_once_
  mutable std::unique_ptr<std::once_flag> grid_once_;  // renewed by every fit/load
  // predict_group_sums: whether the last query was far from every row (the next one then asks
  // for the nearest row first). A cost hint only: the sums do not depend on it, so copies and
  // threads may share it.
  std::shared_ptr<std::atomic<bool>> far_hint_ = std::make_shared<std::atomic<bool>>(false);
  FitSummary summary_;
};

}  // namespace manitrack::plugins
