// The contract between the model file, the compound tracker, the baselines and the
// evaluator: one trained method that turns a stream of sensor frames into per-frame
// estimates of activity, latent pose and full-body pose.
//
// A method is trained from a TrainingSet with a config, saved into (and restored from)
// one StateArchive, and run frame by frame:
//
//   const MethodEntry& m = find_method("compound");
//   std::unique_ptr<Estimator> est = m.train(training_set, {config, registry, &std::cerr});
//   est->reset(seed);
//   for (each frame s) est->step(s, estimate);
//
// Methods are looked up by name in a process-wide table. Libraries that provide methods
// expose a registration function (engine/model: register_compound_methods(), engine/baselines:
// register_baseline_methods()) that an app calls once at start-up; explicit calls, not
// static initialisers, because static libraries drop unreferenced registration objects.
#pragma once

#include <cstdint>
#include <functional>
#include <iosfwd>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/data/contract.hpp"
#include "manitrack/sdk/archive.hpp"
#include "manitrack/sdk/parameters.hpp"

namespace manitrack::engine {

class Config;          // engine/config (INI file + overrides)
class PluginRegistry;  // engine/registry (plugin discovery and creation)
struct SectionSpec;    // engine/config (a declared engine section)

// The estimate for one frame.
struct FrameEstimate {
  int activity = -1;         // index into the estimator's activities(); -1 = none
  double confidence = 0;     // in [0, 1]: share of the deciding particles (or votes) for `activity`
  Eigen::VectorXd latent;    // latent coordinates on that activity's manifold (empty for baselines)
  Eigen::VectorXd pose;      // pose vector y (data::BodyModel encoding), d_y entries
  bool reinitialised = false;  // true when the tracker lost all weight and restarted from the priors
};

// Training data for one method: recordings with their activity index.
struct TrainingSet {
  std::vector<std::string> activities;       // activity names, index = activity id
  std::vector<data::Recording> recordings;   // poses + sensors per recording (rows = frames)
  std::vector<int> activity_of;              // per recording, index into `activities`
  std::vector<std::string> sensor_columns;   // names of the sensor observation columns, d_s entries

  // Builds a TrainingSet from a fold's training part (activity ids from fold.activities,
  // looked up by Recording::activity). Throws manitrack::Error naming a recording whose
  // activity is not in the fold's list.
  static TrainingSet from_fold(const data::Fold& fold, std::vector<std::string> sensor_columns = {});

  // Checks the set is usable (non-empty, consistent dimensions, every activity has frames);
  // throws manitrack::Error saying what is wrong and where.
  void validate() const;
};

// One trained method: the compound tracker or a baseline.
class Estimator {
 public:
  virtual ~Estimator();

  virtual std::string method() const = 0;                          // "compound", "nearest_neighbour", ...
  virtual const std::vector<std::string>& activities() const = 0;  // index = FrameEstimate::activity
  virtual Eigen::Index sensor_dim() const = 0;                     // d_s expected by step()
  virtual Eigen::Index pose_dim() const = 0;                       // d_y of FrameEstimate::pose
  virtual Eigen::Index latent_dim() const { return 0; }            // max latent dim, 0 = none

  // Start of a new sequence: forget the past, reseed the random number generator.
  virtual void reset(std::uint64_t seed) = 0;
  // One frame. `s` has sensor_dim() entries; NaN marks a missing value, which the method
  // must leave out (not treat as 0). `out` is reused across frames to avoid allocation.
  virtual void step(const Eigen::Ref<const Eigen::VectorXd>& s, FrameEstimate& out) = 0;
  // Whether step() alone can run the method. False for an offline method, one that looks at
  // future frames (forward-backward smoothing, centred windows): it runs only through
  // estimate_sequence(), on a whole recorded sequence, and its step() throws.
  virtual bool causal() const { return true; }
  // A whole recorded sequence at once (rows = frames, NaN = missing). The default resets with
  // `seed` and calls step() on every row, so a causal method gives exactly its online estimates;
  // an offline method overrides it and may use every frame for each estimate. `out` gets one
  // estimate per row.
  virtual void estimate_sequence(const Eigen::Ref<const Eigen::MatrixXd>& sensors, std::uint64_t seed,
                                 std::vector<FrameEstimate>& out);
  // Run-time options: the one section of a trained method whose values may change without
  // retraining (the compound tracker's [tracker]; manitrack-track --set tracker.key=value).
  // Empty name = the method has none (the baselines). `values` are the current ones, every
  // declared key present.
  struct RuntimeOptions {
    std::string section;                  // "tracker"
    std::vector<ParameterSpec> parameters;
    std::map<std::string, std::string> values;
  };
  virtual RuntimeOptions runtime_options() const { return {}; }
  // Replaces them with `values` (resolved against runtime_options().parameters: every key
  // present, each checked); the next reset() starts with them. The default throws.
  virtual void set_runtime_options(const ParameterValues& values);
  // Fitted state; the method's `load` function restores it. Use put_nested() to store
  // plugin states inside it.
  virtual void save(StateArchive& archive) const = 0;
  // An estimator that wraps a method (engine/model SensorFitEstimator: [sensor_fit]) returns it;
  // a method itself returns nullptr. See estimator_as().
  virtual const Estimator* wrapped() const { return nullptr; }
};

// `e`, or the method it wraps (and so on), as a T; nullptr when none is one. What code that needs
// a method's own interface (the compound tracker's particle mass) uses instead of a dynamic_cast
// on the estimator it was handed, which may be a wrapper.
template <class T>
const T* estimator_as(const Estimator& e) {
  for (const Estimator* p = &e; p != nullptr; p = p->wrapped())
    if (const T* typed = dynamic_cast<const T*>(p)) return typed;
  return nullptr;
}

// What a train function gets besides the data.
struct TrainContext {
  const Config& config;
  const PluginRegistry& registry;
  std::ostream* log = nullptr;   // progress/summary lines (nullptr = silent)
  bool progress = false;         // also draw in-place progress (log is a terminal)
};

// One entry of the method table.
struct MethodEntry {
  std::string name;  // value of `[model] method`
  std::string doc;   // one line
  std::function<std::unique_ptr<Estimator>(const TrainingSet&, const TrainContext&)> train;
  std::function<std::unique_ptr<Estimator>(const StateArchive&, const PluginRegistry&)> load;
  // Optional: appends the sections of its own that this method reads (e.g. [direct_regression])
  // when the config has them, so that validation knows their keys. Given the config being
  // validated, since a section's keys may depend on the plugin it names.
  std::function<void(const Config&, const PluginRegistry&, std::vector<SectionSpec>&)> sections;
  // Optional: the same from an archive the caller gives away (take_estimator): the method may
  // move the trained matrices out of it instead of copying them (take_nested).
  std::function<std::unique_ptr<Estimator>(StateArchive&&, const PluginRegistry&)> load_owned;
};

// Adds (or replaces, so that calling a registration function twice is harmless) a method.
void register_method(MethodEntry entry);
// Throws manitrack::Error listing the registered names (and the nearest one) when absent.
const MethodEntry& find_method(const std::string& name);
std::vector<std::string> method_names();

// Nesting of archives: an estimator stores the fitted state of each of its plugins (and
// anything else) under a key prefix of its own archive, e.g. "activity.3.embedder".
// The inner archive's plugin name and state_version travel with it; `plugin_version`
// (the plugin's semantic version) is recorded so that a loader can report a mismatch.
void put_nested(StateArchive& outer, const std::string& prefix, const StateArchive& inner,
                const std::string& plugin_version = {});
StateArchive get_nested(const StateArchive& outer, const std::string& prefix);
// get_nested that moves the entries out of `outer` (they are erased there) instead of copying
// them: restoring a model copies each stored matrix once, into the plugin, not at every level.
StateArchive take_nested(StateArchive& outer, const std::string& prefix);
// The plugin version stored by put_nested ("" if none was given).
std::string nested_plugin_version(const StateArchive& outer, const std::string& prefix);

// Indices of the first occurrence of each distinct row of `m`, ascending. Clean virtual sensors
// can repeat a sensor vector exactly (a held frame in the mocap), and leave-one-out bandwidth
// selection collapses on such pairs: regressions on sensor inputs fit each vector once.
std::vector<Eigen::Index> unique_rows(const Eigen::Ref<const Eigen::MatrixXd>& m);

}  // namespace manitrack::engine
