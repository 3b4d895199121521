// Capabilities: what the engine may ask of a plugin beyond its kind's interface. A plugin
// opts in by also deriving from the capability class; the engine asks with
// capability<C>(plugin), which is null when the plugin does not have it. Nothing in the
// engine reads a plugin's parameter names or saved-state keys.
//
//   ReportsFit       what fit() chose, for the training summary (any kind).
//   SharedBandwidth  a kernel regressor whose single bandwidth the engine can read after a
//                    fit and impose on new instances ([train] readout_bandwidth = pooled, the
//                    direct_regression baseline).
//   grouped regression -- Regressor::fit_grouped / predict_grouped / predict_group_sums
//                    (plugin.hpp); group_count() > 0 after fit_grouped() says it is there.
//   ReweightedGroupSums  a grouped kernel regressor that gives, in the same search as
//                    predict_group_sums, a second set of group sums whose kernel at each row is
//                    multiplied by a weight the caller gives per row (a product kernel with a
//                    feature the regressor does not index: [train] evidence_kernel = product).
//
// The key functions (destructors) are in libmanitrack_sdk, so the typeinfo is unique and the
// cross-cast works across plugin libraries built with hidden visibility. (Added in SDK ABI 4.)
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/sdk/export.hpp"
#include "manitrack/sdk/plugin.hpp"

namespace manitrack {

// One named fitted quantity for the summary: a scalar or a short vector (e.g. one bandwidth
// per input dimension).
struct FitValue {
  std::string name;
  Eigen::VectorXd values;
};

class MANITRACK_SDK_API ReportsFit {
 public:
  virtual ~ReportsFit();
  // What the last fit() (or load()) chose, in words; empty when there is nothing to say.
  // May span lines. Throws manitrack::Error before fit/load.
  virtual std::string fit_report() const = 0;
  // Fitted numbers worth a line of the summary each (bandwidths, factors). Default: none.
  virtual std::vector<FitValue> fit_values() const { return {}; }
};

class MANITRACK_SDK_API SharedBandwidth {
 public:
  virtual ~SharedBandwidth();
  // Parameter values under which fit() selects ONE bandwidth for every input dimension; the
  // engine merges them under the user's own (a config value wins).
  virtual std::map<std::string, std::string> scalar_bandwidth_parameters() const = 0;
  // Parameter values that make a new instance use bandwidth `h` (input units) as it is, with no
  // selection, for every input dimension.
  virtual std::map<std::string, std::string> fixed_bandwidth_parameters(double h) const = 0;
  // After fit()/load(): the bandwidth in use when it is one number for every input dimension,
  // else nullopt (a per-dimension fit). Throws manitrack::Error before fit/load.
  virtual std::optional<double> scalar_bandwidth() const = 0;
};

class MANITRACK_SDK_API ReweightedGroupSums {
 public:
  virtual ~ReweightedGroupSums();
  // Asked once per query with the training rows whose kernels enter the sums (indices into the
  // rows of the last fit_grouped()'s X, in any order) and each one's kernel exponent u2 (the
  // kernel is exp(-u2 / 2): for a Gaussian kernel the squared distance in bandwidths); writes
  // each row's log extra weight into `log_weight` (rows.size() values; -inf leaves the row out
  // of the second sums). Why a batch: one call per query, not per row. Why u2: a caller can
  // also reshape the kernel within its reach (e.g. widen it). The callback must not query the
  // same regressor again (the regressor may hold the rows in per-thread buffers meanwhile).
  using RowLogWeights = std::function<void(const std::vector<Eigen::Index>& rows, const std::vector<double>& u2,
                                           std::vector<double>& log_weight)>;
  // Output columns [begin, end) of a set of means that the caller reads (end = -1: to the last);
  // the others are not computed (left as they were). Why: a caller that reads the sensor columns
  // of one set and the pose of the other halves the accumulation.
  struct Columns {
    Eigen::Index begin = 0;
    Eigen::Index end = -1;
  };
  // For ONE query xq (1 x input_dim): log_mass (1 x G) and means (G x output_dim) exactly as
  // Regressor::predict_group_sums gives them, and log_mass2 / means2 (same shapes) the same sums
  // with row i's kernel times exp(log_weight_i), over the same rows (a truncated kernel's reach
  // is the first sums'): log_mass2(g) = log sum_{i in g} k(xq, x_i) exp(log_weight_i) with the
  // same additive constant as log_mass(g), -inf (and NaN means2) for a group whose rows all have
  // weight 0; each set of means in its `columns` only. Throws manitrack::Error before
  // fit_grouped, on a shape, a column range outside the outputs or a non-finite query.
  virtual void predict_group_sums_reweighted(const MatrixRef& xq, const RowLogWeights& row_log_weights,
                                             Eigen::Ref<Eigen::MatrixXd> log_mass, Eigen::Ref<Eigen::MatrixXd> means,
                                             Eigen::Ref<Eigen::MatrixXd> log_mass2, Eigen::Ref<Eigen::MatrixXd> means2,
                                             Columns columns, Columns columns2) const = 0;
  // Rows of the last fit_grouped()'s X (the range of the row indices above); 0 before.
  virtual Eigen::Index training_rows() const = 0;
};

// The capability C of `plugin`, or null.
template <class C>
C* capability(Plugin& plugin) {
  return dynamic_cast<C*>(&plugin);
}
template <class C>
const C* capability(const Plugin& plugin) {
  return dynamic_cast<const C*>(&plugin);
}

}  // namespace manitrack
