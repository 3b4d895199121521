#include "manitrack/engine/compound_model.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "manitrack/engine/estimator.hpp"
#include "manitrack/engine/registry.hpp"
#include "manitrack/sdk/capabilities.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::engine {
namespace {

constexpr const char* kArchiveName = "manitrack.compound";
constexpr int kArchiveVersion = 1;

const char* const kRoles[] = {"embedder", "pose_regressor", "sensor_regressor", "prior", "dynamics", "pose_readout"};

void put_strings(StateArchive& ar, const std::string& key, const std::vector<std::string>& list) {
  ar.put(key + ".count", static_cast<std::int64_t>(list.size()));
  for (std::size_t i = 0; i < list.size(); ++i) ar.put(key + "." + std::to_string(i), list[i]);
}

std::vector<std::string> get_strings(const StateArchive& ar, const std::string& key) {
  const std::int64_t n = ar.get_int(key + ".count");
  if (n < 0 || n > 1'000'000) throw Error("model state: '" + key + ".count' is " + std::to_string(n));
  std::vector<std::string> list;
  for (std::int64_t i = 0; i < n; ++i) list.push_back(ar.get_string(key + "." + std::to_string(i)));
  return list;
}

Eigen::MatrixXd as_column(const Eigen::VectorXd& v) { return v; }

Eigen::VectorXd get_vector(const StateArchive& ar, const std::string& key, Eigen::Index expected) {
  const Eigen::MatrixXd& m = ar.get_matrix(key);
  if (m.cols() != 1 || (expected >= 0 && m.rows() != expected)) {
    throw Error("model state: '" + key + "' is " + std::to_string(m.rows()) + " x " + std::to_string(m.cols()) +
                ", expected " + (expected >= 0 ? std::to_string(expected) + " x 1" : std::string("one column")));
  }
  return m.col(0);
}

int major_version(const std::string& v) { return std::atoi(v.c_str()); }

// A grouped kernel sum of the model (the pooled readout, the evidence density) under `prefix`:
// the plugin's state and parameters, its input history, its rows per group and, when set, the
// flag that its outputs end with the sensor readings.
void put_grouped_sum(StateArchive& ar, const std::string& prefix, const Regressor& sum, const ComponentRecord& record,
                     const data::ObservationHistory& history, const Eigen::VectorXd& group_rows, bool sensor_outputs) {
  StateArchive inner;
  sum.save(inner);
  put_nested(ar, prefix, inner, record.version);
  for (const auto& [k, v] : record.parameters) ar.put(prefix + ":param." + k, v);
  ar.put(prefix + ":history", history.to_string());
  ar.put(prefix + ":group_rows", as_column(group_rows));
  if (sensor_outputs) ar.put(prefix + ":sensor_outputs", static_cast<std::int64_t>(1));
}

// An optional 0/1 entry (absent = false).
bool get_flag(const StateArchive& ar, const std::string& key) {
  if (!ar.has(key)) return false;
  const std::int64_t v = ar.get_int(key);
  if (v != 0 && v != 1)
    throw Error("model state: " + key + " is " + std::to_string(v) + ", expected 0 or 1; the model file is corrupt.");
  return v == 1;
}

template <class T>
std::shared_ptr<T> restore(StateArchive& ar, const std::string& prefix, const std::string& activity,
                           const char* role, const PluginRegistry& registry, ComponentRecord& record,
                           const CompoundModel::ParameterOverrides& overrides) {
  const StateArchive inner = take_nested(ar, prefix);
  record.role = role;
  record.plugin = inner.plugin;
  record.version = nested_plugin_version(ar, prefix);
  const std::string lead = prefix + ":param.";
  for (auto it = ar.entries().lower_bound(lead);
       it != ar.entries().end() && it->first.compare(0, lead.size(), lead) == 0; ++it) {
    record.parameters[it->first.substr(lead.size())] = std::get<std::string>(it->second);
  }
  if (auto o = overrides.find(role); o != overrides.end()) {
    for (const auto& [k, v] : o->second) record.parameters[k] = v;
  }
  const std::string where = "activity '" + activity + "', role " + role + ", plugin '" + record.plugin + "'";
  if (!registry.has(record.plugin)) {
    std::string dirs;
    for (const auto& d : registry.search_directories()) {
      dirs += (dirs.empty() ? "" : ", ") + d.path + " (" + d.origin + (d.refused.empty() ? "" : ", refused: " + d.refused) +
              ")";
    }
    throw Error("the model needs plugin '" + record.plugin + "' (version " + record.version + ") for " + where +
                ", which is not installed; searched: " + (dirs.empty() ? std::string("no directory") : dirs) +
                "; add the directory that holds it with " + registry.remedy());
  }
  const PluginInfo& info = registry.info(record.plugin);
  if (!record.version.empty() && major_version(info.version) != major_version(record.version)) {
    throw Error("the model was trained with plugin '" + record.plugin + "' version " + record.version + " (" +
                where + "), the installed one is version " + info.version + " (" + info.file +
                "); a different major version cannot read the state: retrain the model");
  }
  std::shared_ptr<T> object = registry.create<T>(record.plugin, record.parameters, "model file, " + where);
  try {
    object->load(inner);
  } catch (const Error& e) {
    throw Error("cannot restore " + where + " from the model file: " + e.what());
  }
  return object;
}

}  // namespace

bool SwitchingTables::find(int manifold, int grid, const Eigen::ArrayXd& inv_var, Eigen::MatrixXd& table) const {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const Table& t : tables_) {
    if (t.manifold != manifold || t.grid != grid || t.inv_var.size() != inv_var.size()) continue;
    if (std::memcmp(t.inv_var.data(), inv_var.data(), sizeof(double) * static_cast<std::size_t>(inv_var.size())) != 0)
      continue;
    table = t.table;
    return true;
  }
  return false;
}

void SwitchingTables::add(Table table) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const Table& t : tables_) {
    if (t.manifold == table.manifold && t.grid == table.grid && t.inv_var.size() == table.inv_var.size() &&
        std::memcmp(t.inv_var.data(), table.inv_var.data(), sizeof(double) * static_cast<std::size_t>(t.inv_var.size())) == 0)
      return;  // already there (two trackers of one model)
  }
  tables_.push_back(std::move(table));
}

std::vector<SwitchingTables::Table> SwitchingTables::tables() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return tables_;
}

bool CompoundModel::has_pose_readout() const {
  if (manifolds.empty()) return false;
  for (const auto& m : manifolds) {
    if (!m.pose_readout) return false;
  }
  return true;
}

Eigen::Index CompoundModel::max_latent_dim() const {
  Eigen::Index d = 0;
  for (const auto& m : manifolds) d = std::max(d, m.latent_dim);
  return d;
}

void CompoundModel::save(StateArchive& ar) const {
  ar.plugin = kArchiveName;
  ar.state_version = kArchiveVersion;
  put_strings(ar, "activities", activities);
  put_strings(ar, "sensor_columns", sensor_columns);
  ar.put("global_manifold", static_cast<std::int64_t>(global_manifold));
  ar.put("pose_dim", static_cast<std::int64_t>(pose_dim));
  ar.put("sensor_dim", static_cast<std::int64_t>(sensor_dim));
  ar.put("standing_pose", as_column(standing_pose));
  ar.put("manifolds", static_cast<std::int64_t>(manifolds.size()));
  if (pooled_readout)
    put_grouped_sum(ar, "pooled_readout", *pooled_readout, pooled_readout_record, readout_history, pooled_group_rows,
                    pooled_sensor_outputs);
  if (evidence_density)
    put_grouped_sum(ar, "evidence_density", *evidence_density, evidence_density_record, evidence_history,
                    evidence_group_rows, evidence_sensor_outputs);
  if (has_readout_product()) {
    ar.put("readout_product:history", evidence_history.to_string());
    ar.put("readout_product:features", readout_product_features);
    ar.put("readout_product:bandwidth", readout_product_bandwidth);
    ar.put("readout_product:group_rows", as_column(readout_product_group_rows));
    if (evidence_product) ar.put("readout_product:evidence", static_cast<std::int64_t>(1));
  }
  const std::vector<SwitchingTables::Table> tables =
      switching_tables ? switching_tables->tables() : std::vector<SwitchingTables::Table>();
  ar.put("switching_tables", static_cast<std::int64_t>(tables.size()));
  for (std::size_t k = 0; k < tables.size(); ++k) {
    const std::string p = "switching_table." + std::to_string(k);
    ar.put(p + ".manifold", static_cast<std::int64_t>(tables[k].manifold));
    ar.put(p + ".grid", static_cast<std::int64_t>(tables[k].grid));
    ar.put(p + ".inv_var", as_column(tables[k].inv_var));
    ar.put(p + ".table", tables[k].table);
  }
  for (std::size_t i = 0; i < manifolds.size(); ++i) {
    const ActivityModel& a = manifolds[i];
    const std::string p = "manifold." + std::to_string(i);
    ar.put(p + ".name", a.name);
    ar.put(p + ".frames", static_cast<std::int64_t>(a.frames));
    ar.put(p + ".latent_dim", static_cast<std::int64_t>(a.latent_dim));
    ar.put(p + ".var_x", as_column(a.var_x));
    ar.put(p + ".var_s_data", as_column(a.var_s_data));
    ar.put(p + ".var_s_residual", as_column(a.var_s_residual));
    ar.put(p + ".var_y", as_column(a.var_y));
    ar.put(p + ".latent_train", a.latent_train);
    ar.put(p + ".activity_train", Eigen::MatrixXd(a.activity_train.cast<double>()));
    ar.put(p + ".embedding_report", a.embedding_report);
    const Plugin* objects[] = {a.embedder.get(), a.pose_regressor.get(), a.sensor_regressor.get(), a.prior.get(),
                               a.dynamics.get(), a.pose_readout.get()};
    const std::size_t roles = a.pose_readout ? 6 : 5;  // the optional readout is stored only when present
    if (a.components.size() != roles) {
      throw Error("CompoundModel::save: manifold '" + a.name + "' lacks its component records");
    }
    for (std::size_t r = 0; r < roles; ++r) {
      if (objects[r] == nullptr) {
        throw Error("CompoundModel::save: manifold '" + a.name + "' has no " + kRoles[r]);
      }
      StateArchive inner;
      objects[r]->save(inner);
      const std::string q = p + "." + kRoles[r];
      put_nested(ar, q, inner, a.components[r].version);
      for (const auto& [k, v] : a.components[r].parameters) ar.put(q + ":param." + k, v);
    }
  }
}

CompoundModel CompoundModel::load(StateArchive ar, const PluginRegistry& registry,
                                  const ParameterOverrides& overrides) {
  ar.require_version(kArchiveName, kArchiveVersion);
  CompoundModel model;
  model.activities = get_strings(ar, "activities");
  model.sensor_columns = get_strings(ar, "sensor_columns");
  model.global_manifold = ar.get_int("global_manifold") != 0;
  model.pose_dim = ar.get_int("pose_dim");
  model.sensor_dim = ar.get_int("sensor_dim");
  model.standing_pose = get_vector(ar, "standing_pose", model.pose_dim);
  // (Files written before the pooled readout held an "activity_density" instead; it is
  // ignored: pose_estimate = readout_bayes then asks for a retrained model.)
  if (ar.has("pooled_readout:plugin")) {
    model.pooled_readout = restore<Regressor>(ar, "pooled_readout", "(all)", "pooled_readout", registry,
                                              model.pooled_readout_record, overrides);
    // (Files written before the observation history read s_t alone.)
    if (ar.has("pooled_readout:history"))
      model.readout_history =
          data::ObservationHistory::parse(ar.get_string("pooled_readout:history"), "model state: pooled_readout:history");
    model.pooled_sensor_outputs = get_flag(ar, "pooled_readout:sensor_outputs");
    if (model.pooled_readout->output_dim() != model.pooled_output_dim())
      throw Error("model state: the pooled readout gives " + std::to_string(model.pooled_readout->output_dim()) +
                  " outputs, expected " + std::to_string(model.pooled_output_dim()) + " (the pose" +
                  (model.pooled_sensor_outputs ? " and the sensor readings" : "") + "); the model file is corrupt.");
    if (model.pooled_readout->input_dim() != model.sensor_dim * static_cast<Eigen::Index>(model.readout_history.size()))
      throw Error("model state: the pooled readout takes " + std::to_string(model.pooled_readout->input_dim()) +
                  " inputs, its history of " + std::to_string(model.readout_history.size()) + " blocks of " +
                  std::to_string(model.sensor_dim) + " sensor values makes a different number; the model file is "
                  "corrupt.");
    if (ar.has("pooled_readout:group_rows")) {
      model.pooled_group_rows = get_vector(ar, "pooled_readout:group_rows", -1);
      if (model.pooled_group_rows.size() != model.pooled_readout->group_count() ||
          !(model.pooled_group_rows.array() >= 0).all())
        throw Error("model state: pooled_readout:group_rows disagrees with the pooled readout's groups; the model "
                    "file is corrupt.");
    }
  }
  if (ar.has("evidence_density:plugin")) {
    model.evidence_density = restore<Regressor>(ar, "evidence_density", "(all)", "evidence_density", registry,
                                                model.evidence_density_record, overrides);
    model.evidence_history = data::ObservationHistory::parse(ar.get_string("evidence_density:history"),
                                                             "model state: evidence_density:history");
    model.evidence_group_rows = get_vector(ar, "evidence_density:group_rows", -1);
    model.evidence_sensor_outputs = get_flag(ar, "evidence_density:sensor_outputs");
    if (model.evidence_density->output_dim() != (model.evidence_sensor_outputs ? model.sensor_dim : 1))
      throw Error("model state: the evidence density gives " + std::to_string(model.evidence_density->output_dim()) +
                  " outputs, expected " + (model.evidence_sensor_outputs ? std::to_string(model.sensor_dim) + " (the sensor readings)" : std::string("1")) +
                  "; the model file is corrupt.");
    if (!model.pooled_readout || !model.evidence_history.causal() ||
        model.evidence_density->input_dim() !=
            model.sensor_dim * static_cast<Eigen::Index>(model.evidence_history.size()) ||
        model.evidence_density->group_count() != model.pooled_readout->group_count() ||
        model.evidence_group_rows.size() != model.evidence_density->group_count() ||
        !(model.evidence_group_rows.array() > 0).all())
      throw Error("model state: the evidence density (history " + model.evidence_history.to_string() + ", " +
                  std::to_string(model.evidence_density->input_dim()) + " inputs, " +
                  std::to_string(model.evidence_density->group_count()) +
                  " groups) disagrees with the pooled readout, its history or its rows per group; the model file "
                  "is corrupt.");
  }
  if (ar.has("readout_product:features")) {
    const data::ObservationHistory history = data::ObservationHistory::parse(
        ar.get_string("readout_product:history"), "model state: readout_product:history");
    if (model.evidence_density && history.to_string() != model.evidence_history.to_string())
      throw Error("model state: readout_product:history " + history.to_string() +
                  " is not the evidence density's history " + model.evidence_history.to_string() +
                  "; the model file is corrupt.");
    model.evidence_history = history;
    model.readout_product_features = ar.get_matrix("readout_product:features");
    model.readout_product_bandwidth = ar.get_real("readout_product:bandwidth");
    model.readout_product_group_rows = get_vector(ar, "readout_product:group_rows", -1);
    model.evidence_product = get_flag(ar, "readout_product:evidence");
    const ReweightedGroupSums* reweighted =
        model.pooled_readout ? capability<ReweightedGroupSums>(*model.pooled_readout) : nullptr;
    const auto corrupt = [](const std::string& what) {
      return Error("model state: the readout product's " + what + "; the model file is corrupt.");
    };
    if (!reweighted)
      throw corrupt("pooled readout is missing or cannot reweigh its sums (SDK capability ReweightedGroupSums)");
    if (!history.causal() || !history.extends(model.readout_history))
      throw corrupt("history " + history.to_string() + " is not causal or does not begin with the readout's (" +
                    model.readout_history.to_string() + ")");
    const Eigen::Index extra =
        model.sensor_dim * static_cast<Eigen::Index>(history.size()) - model.pooled_readout->input_dim();
    const Eigen::MatrixXd& f = model.readout_product_features;
    if (extra < 1 || f.rows() != extra || f.cols() != reweighted->training_rows())
      throw corrupt("readout_product:features are " + std::to_string(f.rows()) + " x " + std::to_string(f.cols()) +
                    ", expected " + std::to_string(extra) + " x " + std::to_string(reweighted->training_rows()) +
                    " (the history's further values x the pooled readout's rows)");
    if ((f.array().isInf()).any()) throw corrupt("readout_product:features hold an infinite value (expected finite or NaN)");
    if (model.readout_product_group_rows.size() != model.pooled_readout->group_count() ||
        !(model.readout_product_group_rows.array() > 0).all())
      throw corrupt("readout_product:group_rows has " + std::to_string(model.readout_product_group_rows.size()) +
                    " entries, expected " + std::to_string(model.pooled_readout->group_count()) + " values > 0");
    const double h = model.readout_product_bandwidth;
    if (!(h > 1e-150) || !(h < 1e150))
      throw corrupt("readout_product:bandwidth is " + std::to_string(h) + ", expected between 1e-150 and 1e150");
    if (model.evidence_product && model.evidence_density)
      throw corrupt("readout_product:evidence is set next to an evidence density (expected one of them)");
    if (model.evidence_product) model.evidence_group_rows = model.readout_product_group_rows;
  }
  const std::int64_t count = ar.get_int("manifolds");
  if (count < 1 || count > 100000) throw Error("model state: 'manifolds' is " + std::to_string(count));
  for (std::int64_t i = 0; i < count; ++i) {
    ActivityModel a;
    const std::string p = "manifold." + std::to_string(i);
    a.name = ar.get_string(p + ".name");
    a.frames = ar.get_int(p + ".frames");
    a.latent_dim = ar.get_int(p + ".latent_dim");
    a.var_x = get_vector(ar, p + ".var_x", a.latent_dim);
    a.var_s_data = get_vector(ar, p + ".var_s_data", model.sensor_dim);
    a.var_s_residual = get_vector(ar, p + ".var_s_residual", model.sensor_dim);
    a.var_y = get_vector(ar, p + ".var_y", model.pose_dim);
    a.latent_train = ar.get_matrix(p + ".latent_train");
    {
      // Activity labels of the training frames (global_manifold): whole numbers below the
      // activity count, checked before the cast (a double out of int's range is undefined).
      const Eigen::MatrixXd& labels = ar.get_matrix(p + ".activity_train");
      const double count = static_cast<double>(model.activities.size());
      if (labels.cols() != 1 ||
          !(labels.array() >= 0 && labels.array() < count && labels.array() == labels.array().floor()).all())
        throw Error("model state: '" + p + ".activity_train' is " + std::to_string(labels.rows()) + " x " +
                    std::to_string(labels.cols()) + ", expected one column of activity numbers 0.." +
                    std::to_string(static_cast<long long>(model.activities.size()) - 1) + "; the model file is corrupt.");
      a.activity_train = labels.col(0).cast<int>();
    }
    a.embedding_report = ar.get_string(p + ".embedding_report");
    a.components.resize(5);
    a.embedder = restore<Embedder>(ar, p + ".embedder", a.name, kRoles[0], registry, a.components[0], overrides);
    a.pose_regressor = restore<Regressor>(ar, p + ".pose_regressor", a.name, kRoles[1], registry, a.components[1], overrides);
    a.sensor_regressor =
        restore<Regressor>(ar, p + ".sensor_regressor", a.name, kRoles[2], registry, a.components[2], overrides);
    a.prior = restore<Prior>(ar, p + ".prior", a.name, kRoles[3], registry, a.components[3], overrides);
    a.dynamics = restore<Dynamics>(ar, p + ".dynamics", a.name, kRoles[4], registry, a.components[4], overrides);
    if (ar.has(p + ".pose_readout:plugin")) {  // optional; absent in models trained without one
      a.components.resize(6);
      a.pose_readout =
          restore<Regressor>(ar, p + ".pose_readout", a.name, kRoles[5], registry, a.components[5], overrides);
    }
    model.manifolds.push_back(std::move(a));
  }
  // (Files written before the tables have none: the tracker tabulates.)
  const std::int64_t tables = ar.has("switching_tables") ? ar.get_int("switching_tables") : 0;
  if (tables < 0 || tables > 100000) throw Error("model state: 'switching_tables' is " + std::to_string(tables));
  if (!overrides.count("pose_regressor")) {  // another f_x->y makes other tables
    for (std::int64_t k = 0; k < tables; ++k) {
      const std::string p = "switching_table." + std::to_string(k);
      SwitchingTables::Table t;
      t.manifold = static_cast<int>(ar.get_int(p + ".manifold"));
      t.grid = static_cast<int>(ar.get_int(p + ".grid"));
      t.inv_var = get_vector(ar, p + ".inv_var", model.pose_dim);
      t.table = ar.get_matrix(p + ".table");
      if (t.manifold < 0 || t.manifold >= count || t.grid < 2 || t.table.rows() != t.grid || t.table.cols() != t.grid)
        throw Error("model state: '" + p + "' is not a " + std::to_string(t.grid) + " x " + std::to_string(t.grid) +
                    " table of one of the " + std::to_string(count) + " manifolds");
      model.switching_tables->add(std::move(t));
    }
  }
  return model;
}

StandingPoseResult standing_pose(const std::vector<data::Recording>& recordings, const StandingPoseOptions& options) {
  if (recordings.empty()) throw Error("standing_pose: no recordings");
  if (options.lead_frames < 1) throw Error("standing_pose: lead_frames must be at least 1");
  const Eigen::Index dy = recordings.front().poses.cols();
  const Eigen::Index lead = options.lead_frames;

  std::vector<double> speed(recordings.size(), 0.0);
  for (std::size_t r = 0; r < recordings.size(); ++r) {
    const Eigen::MatrixXd& y = recordings[r].poses;
    const Eigen::Index n = std::min<Eigen::Index>(lead, y.rows());
    double sum = 0;
    for (Eigen::Index i = 1; i < n; ++i) sum += (y.row(i) - y.row(i - 1)).norm();
    speed[r] = n > 1 ? sum / static_cast<double>(n - 1) : 0.0;
  }
  std::vector<double> sorted = speed;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];

  StandingPoseResult result;
  result.pose = Eigen::VectorXd::Zero(dy);
  Eigen::Index used_frames = 0;
  for (std::size_t r = 0; r < recordings.size(); ++r) {
    const data::Recording& rec = recordings[r];
    bool use;
    if (!options.activities.empty()) {
      use = std::find(options.activities.begin(), options.activities.end(), rec.activity) != options.activities.end();
    } else {
      use = speed[r] <= options.max_lead_speed_ratio * median;
    }
    if (!use || rec.poses.rows() == 0) {
      result.rejected.push_back(rec.name);
      continue;
    }
    const Eigen::Index n = std::min<Eigen::Index>(lead, rec.poses.rows());
    result.pose += rec.poses.topRows(n).colwise().sum().transpose();
    used_frames += n;
    result.used.push_back(rec.name);
  }
  if (used_frames == 0) {
    throw Error(options.activities.empty()
                    ? std::string("standing_pose: no recording starts standing (all lead-ins move)")
                    : "standing_pose: no recording of the listed standing activities");
  }
  result.pose /= static_cast<double>(used_frames);
  return result;
}

}  // namespace manitrack::engine
