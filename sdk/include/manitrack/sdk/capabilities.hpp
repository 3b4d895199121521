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
//
// The key functions (destructors) are in libmanitrack_sdk, so the typeinfo is unique and the
// cross-cast works across plugin libraries built with hidden visibility. (Added in SDK ABI 4.)
#pragma once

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
