#include "manitrack/engine/estimator.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>

#include "manitrack/sdk/error.hpp"
#include "manitrack/sdk/parameters.hpp"

namespace manitrack::engine {
namespace {

struct MethodTable {
  std::mutex mutex;
  std::map<std::string, MethodEntry> entries;
};

MethodTable& table() {
  static MethodTable t;
  return t;
}


}  // namespace

Estimator::~Estimator() = default;

void Estimator::set_runtime_options(const ParameterValues&) {
  throw Error("method '" + method() + "' has no options that can change after training");
}

void Estimator::estimate_sequence(const Eigen::Ref<const Eigen::MatrixXd>& sensors, std::uint64_t seed,
                                  std::vector<FrameEstimate>& out) {
  out.resize(static_cast<std::size_t>(sensors.rows()));
  reset(seed);
  Eigen::VectorXd s(sensors.cols());
  for (Eigen::Index t = 0; t < sensors.rows(); ++t) {
    s = sensors.row(t).transpose();  // rows of a column-major matrix are strided: copy once
    step(s, out[static_cast<std::size_t>(t)]);
  }
}

TrainingSet TrainingSet::from_fold(const data::Fold& fold, std::vector<std::string> sensor_columns) {
  TrainingSet set;
  set.activities = fold.activities;
  set.sensor_columns = std::move(sensor_columns);
  set.recordings = fold.train;
  for (const auto& rec : fold.train) {
    auto it = std::find(fold.activities.begin(), fold.activities.end(), rec.activity);
    if (it == fold.activities.end()) {
      throw Error("fold '" + fold.name + "': training recording '" + rec.name + "' has activity '" +
                  rec.activity + "', which is not in the fold's activity list");
    }
    set.activity_of.push_back(static_cast<int>(it - fold.activities.begin()));
  }
  return set;
}

void TrainingSet::validate() const {
  if (activities.empty()) throw Error("training set: no activities");
  if (recordings.empty()) throw Error("training set: no recordings");
  if (activity_of.size() != recordings.size()) {
    throw Error("training set: " + std::to_string(activity_of.size()) + " activity labels for " +
                std::to_string(recordings.size()) + " recordings");
  }
  const Eigen::Index dy = recordings.front().poses.cols();
  const Eigen::Index ds = recordings.front().sensors.cols();
  if (!sensor_columns.empty() && static_cast<Eigen::Index>(sensor_columns.size()) != ds) {
    throw Error("training set: " + std::to_string(sensor_columns.size()) + " sensor column names for " +
                std::to_string(ds) + " sensor columns");
  }
  std::vector<Eigen::Index> frames(activities.size(), 0);
  for (std::size_t r = 0; r < recordings.size(); ++r) {
    const auto& rec = recordings[r];
    if (activity_of[r] < 0 || activity_of[r] >= static_cast<int>(activities.size())) {
      throw Error("training set: recording '" + rec.name + "' has activity index " +
                  std::to_string(activity_of[r]) + ", expected 0.." + std::to_string(activities.size() - 1));
    }
    if (rec.poses.cols() != dy || rec.sensors.cols() != ds) {
      throw Error("training set: recording '" + rec.name + "' has " + std::to_string(rec.poses.cols()) +
                  " pose and " + std::to_string(rec.sensors.cols()) + " sensor columns, expected " +
                  std::to_string(dy) + " and " + std::to_string(ds) + " like '" + recordings.front().name + "'");
    }
    if (rec.poses.rows() != rec.sensors.rows()) {
      throw Error("training set: recording '" + rec.name + "' has " + std::to_string(rec.poses.rows()) +
                  " pose rows but " + std::to_string(rec.sensors.rows()) + " sensor rows");
    }
    if (!rec.poses.allFinite()) {
      throw Error("training set: recording '" + rec.name + "' has NaN or infinite pose values");
    }
    frames[activity_of[r]] += rec.poses.rows();
  }
  for (std::size_t a = 0; a < activities.size(); ++a) {
    if (frames[a] == 0) throw Error("training set: activity '" + activities[a] + "' has no training frames");
  }
}

void register_method(MethodEntry entry) {
  if (entry.name.empty() || !entry.train || !entry.load) {
    throw Error("register_method: a method needs a name, a train and a load function (got '" + entry.name + "')");
  }
  auto& t = table();
  std::lock_guard<std::mutex> lock(t.mutex);
  std::string name = entry.name;
  t.entries[name] = std::move(entry);
}

const MethodEntry& find_method(const std::string& name) {
  auto& t = table();
  std::lock_guard<std::mutex> lock(t.mutex);
  auto it = t.entries.find(name);
  if (it != t.entries.end()) return it->second;
  std::string list;
  std::vector<std::string> names;
  for (const auto& [n, e] : t.entries) {
    list += (list.empty() ? "" : ", ") + n;
    names.push_back(n);
  }
  if (list.empty()) {
    throw Error("unknown method '" + name + "': no methods are registered (the app must call "
                "register_compound_methods() / register_baseline_methods() first)");
  }
  const std::vector<std::string> near = nearest_names(name, names, 1);
  throw Error("unknown method '" + name + "'; registered methods: " + list +
              (near.empty() ? std::string() : "; did you mean '" + near.front() + "'?"));
}

std::vector<std::string> method_names() {
  auto& t = table();
  std::lock_guard<std::mutex> lock(t.mutex);
  std::vector<std::string> names;
  for (const auto& [n, e] : t.entries) names.push_back(n);
  return names;
}

// Nested entries are stored as "<prefix>/<key>"; the inner archive's identity as
// "<prefix>:plugin", "<prefix>:state_version" and "<prefix>:plugin_version" (':' never
// appears in a plugin's own keys at that level, so the two cannot collide).
void put_nested(StateArchive& outer, const std::string& prefix, const StateArchive& inner,
                const std::string& plugin_version) {
  outer.put(prefix + ":plugin", inner.plugin);
  outer.put(prefix + ":state_version", static_cast<std::int64_t>(inner.state_version));
  outer.put(prefix + ":plugin_version", plugin_version);
  for (const auto& [key, value] : inner.entries()) outer.entries()[prefix + "/" + key] = value;
}

namespace {

// The nested archive's identity (plugin, state version), without its entries.
StateArchive nested_identity(const StateArchive& outer, const std::string& prefix) {
  if (!outer.has(prefix + ":plugin")) {
    throw Error("state of '" + outer.plugin + "' has no nested state '" + prefix +
                "' (the model file is corrupt or was written by another version)");
  }
  StateArchive inner;
  inner.plugin = outer.get_string(prefix + ":plugin");
  inner.state_version = static_cast<int>(outer.get_int(prefix + ":state_version"));
  return inner;
}

}  // namespace

StateArchive get_nested(const StateArchive& outer, const std::string& prefix) {
  StateArchive inner = nested_identity(outer, prefix);
  const std::string lead = prefix + "/";
  auto it = outer.entries().lower_bound(lead);
  for (; it != outer.entries().end() && it->first.compare(0, lead.size(), lead) == 0; ++it) {
    inner.entries()[it->first.substr(lead.size())] = it->second;
  }
  return inner;
}

StateArchive take_nested(StateArchive& outer, const std::string& prefix) {
  StateArchive inner = nested_identity(outer, prefix);
  const std::string lead = prefix + "/";
  auto it = outer.entries().lower_bound(lead);
  while (it != outer.entries().end() && it->first.compare(0, lead.size(), lead) == 0) {
    // The hint (end of the inner map) keeps insertion amortised constant: keys come sorted.
    inner.entries().emplace_hint(inner.entries().end(), it->first.substr(lead.size()), std::move(it->second));
    it = outer.entries().erase(it);
  }
  return inner;
}

std::string nested_plugin_version(const StateArchive& outer, const std::string& prefix) {
  return outer.has(prefix + ":plugin_version") ? outer.get_string(prefix + ":plugin_version") : std::string();
}

std::vector<Eigen::Index> unique_rows(const Eigen::Ref<const Eigen::MatrixXd>& m) {
  std::vector<Eigen::Index> order(static_cast<std::size_t>(m.rows()));
  for (Eigen::Index i = 0; i < m.rows(); ++i) order[static_cast<std::size_t>(i)] = i;
  const auto less = [&](Eigen::Index a, Eigen::Index b) {
    for (Eigen::Index c = 0; c < m.cols(); ++c)
      if (m(a, c) != m(b, c)) return m(a, c) < m(b, c);
    return a < b;
  };
  std::sort(order.begin(), order.end(), less);
  std::vector<Eigen::Index> keep;
  for (std::size_t k = 0; k < order.size(); ++k)
    if (k == 0 || !(m.row(order[k]).array() == m.row(order[k - 1]).array()).all()) keep.push_back(order[k]);
  std::sort(keep.begin(), keep.end());
  return keep;
}

}  // namespace manitrack::engine
