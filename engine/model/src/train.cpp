#include "manitrack/engine/train.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <ostream>
#include <sstream>

#include "manitrack/engine/registry.hpp"
#include "manitrack/sdk/capabilities.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::engine {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

Eigen::VectorXd column_variance(const Eigen::MatrixXd& m) {
  if (m.rows() < 2) return Eigen::VectorXd::Zero(m.cols());
  const Eigen::RowVectorXd mean = m.colwise().mean();
  return ((m.rowwise() - mean).array().square().colwise().sum() / static_cast<double>(m.rows() - 1)).transpose();
}

std::string format_values(const Eigen::MatrixXd& m) {
  std::string s;
  char buf[32];
  const Eigen::Index n = std::min<Eigen::Index>(m.size(), 4);
  for (Eigen::Index i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof buf, "%s%.4g", i ? " " : "", m.data()[i]);
    s += buf;
  }
  if (m.size() > n) s += " ...";
  return s;
}

// The fitted numbers a plugin reports (capability ReportsFit), for the summary: scalars and
// vectors of up to 16 values.
void collect_fit_values(const Plugin& plugin, const std::string& role,
                        std::vector<std::pair<std::string, std::string>>& out) {
  const ReportsFit* reports = capability<ReportsFit>(plugin);
  if (!reports) return;
  for (const FitValue& v : reports->fit_values()) {
    if (v.values.size() <= 16) out.emplace_back(role + "." + v.name, format_values(v.values));
  }
}

template <class T>
std::shared_ptr<T> make_component(const TrainContext& ctx, Role role, const std::string& activity,
                                  ComponentRecord& record, const std::map<std::string, std::string>& forced = {}) {
  ComponentChoice choice = component(ctx.config, role, activity);
  for (const auto& [k, v] : forced) choice.parameters[k] = v;
  const PluginInfo& info = ctx.registry.info(choice.plugin);
  record.role = section_name(role);
  record.plugin = choice.plugin;
  record.version = info.version;
  // Resolved parameters (defaults filled in) so the model file recreates exactly this object
  // even if a later plugin build changes a default.
  record.parameters = resolve_parameters(info.parameters, choice.parameters, choice.context).values();
  return ctx.registry.create<T>(choice.plugin, record.parameters, choice.context);
}

// Rows 0, k, 2k, ... of m (m itself for k = 1).
Eigen::MatrixXd every_kth(const Eigen::MatrixXd& m, int k) {
  if (k <= 1) return m;
  const Eigen::Index n = (m.rows() + k - 1) / k;
  Eigen::MatrixXd out(n, m.cols());
  for (Eigen::Index i = 0; i < n; ++i) out.row(i) = m.row(i * k);
  return out;
}

// Fits `r` on the distinct rows of X (first occurrences; see unique_rows): held frames in the
// mocap repeat a pose exactly, hence its latent coordinates and clean sensor values, and
// leave-one-out bandwidth selection collapses on such pairs. With `groups` (one per row) the
// fit is grouped (Regressor::fit_grouped) and a row is a duplicate only within its group.
// `kept` (optional): the rows of X that were fitted, in the fit's order.
void fit_distinct(Regressor& r, const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y,
                  const std::vector<int>* groups = nullptr, std::vector<Eigen::Index>* kept = nullptr) {
  Eigen::MatrixXd key = X;
  if (groups) {
    key.conservativeResize(Eigen::NoChange, X.cols() + 1);
    for (Eigen::Index i = 0; i < X.rows(); ++i) key(i, X.cols()) = (*groups)[static_cast<std::size_t>(i)];
  }
  const std::vector<Eigen::Index> distinct = unique_rows(key);
  Eigen::MatrixXd xu(distinct.size(), X.cols()), yu(distinct.size(), Y.cols());
  std::vector<int> gu(groups ? distinct.size() : 0);
  for (std::size_t k = 0; k < distinct.size(); ++k) {
    xu.row(k) = X.row(distinct[k]);
    yu.row(k) = Y.row(distinct[k]);
    if (groups) gu[k] = (*groups)[static_cast<std::size_t>(distinct[k])];
  }
  if (groups) r.fit_grouped(xu, yu, gu);
  else r.fit(xu, yu);
  if (kept) *kept = distinct;
}

// Rows of s without a missing value.
std::vector<Eigen::Index> complete_rows(const Eigen::MatrixXd& s) {
  std::vector<Eigen::Index> complete;
  for (Eigen::Index i = 0; i < s.rows(); ++i) {
    if (s.row(i).allFinite()) complete.push_back(i);
  }
  return complete;
}

struct Rows {
  Eigen::MatrixXd y, s;
  Eigen::VectorXi activity;
  std::vector<Eigen::Index> starts;
};

Rows gather(const TrainingSet& set, int activity, int frame_step) {
  Eigen::Index total = 0;
  for (std::size_t r = 0; r < set.recordings.size(); ++r) {
    if (activity >= 0 && set.activity_of[r] != activity) continue;
    total += (set.recordings[r].poses.rows() + frame_step - 1) / frame_step;
  }
  Rows rows;
  const Eigen::Index dy = set.recordings.front().poses.cols();
  const Eigen::Index ds = set.recordings.front().sensors.cols();
  rows.y.resize(total, dy);
  rows.s.resize(total, ds);
  rows.activity.resize(total);
  Eigen::Index at = 0;
  for (std::size_t r = 0; r < set.recordings.size(); ++r) {
    if (activity >= 0 && set.activity_of[r] != activity) continue;
    const data::Recording& rec = set.recordings[r];
    if (rec.poses.rows() == 0) continue;
    rows.starts.push_back(at);
    for (Eigen::Index i = 0; i < rec.poses.rows(); i += frame_step, ++at) {
      rows.y.row(at) = rec.poses.row(i);
      rows.s.row(at) = rec.sensors.row(i);
      rows.activity[at] = set.activity_of[r];
    }
  }
  return rows;
}

// The readout bandwidth shared by every activity (readout_bandwidth = pooled), as the plugin
// parameters that fix it; empty when each activity tunes its own.
using ForcedParameters = std::map<std::string, std::string>;

ActivityModel train_manifold(const TrainingSet& set, const TrainContext& ctx, int activity, const std::string& name,
                             const TrainOptions& options, const ForcedParameters& readout_forced,
                             ManifoldReport& rep) {
  ActivityModel a;
  a.name = name;
  const std::string config_activity = activity >= 0 ? name : std::string();
  Rows rows = gather(set, activity, options.frame_step);
  a.frames = rows.y.rows();
  rep.name = name;
  rep.frames = a.frames;
  a.components.resize(5);
  a.embedder = make_component<Embedder>(ctx, Role::Embedder, config_activity, a.components[0]);
  a.pose_regressor = make_component<Regressor>(ctx, Role::PoseRegressor, config_activity, a.components[1]);
  a.sensor_regressor = make_component<Regressor>(ctx, Role::SensorRegressor, config_activity, a.components[2]);
  a.prior = make_component<Prior>(ctx, Role::Prior, config_activity, a.components[3]);
  a.dynamics = make_component<Dynamics>(ctx, Role::Dynamics, config_activity, a.components[4]);

  auto stage = [&](const char* what) {
    if (ctx.log && ctx.progress) *ctx.log << "\r  " << name << ": " << what << "...\x1b[K" << std::flush;
  };
  // A plugin's error during fitting gets the activity, the role and the plugin: mid-run, the
  // plugin's own message (e.g. "k = 300 needs at least 301 graph rows") is not enough to act on.
  auto fitting = [&](std::size_t component, const auto& fit) {
    try {
      fit();
    } catch (const Error& e) {
      const ComponentRecord& c = a.components[component];
      throw Error("activity '" + name + "', role " + c.role + ", plugin '" + c.plugin + "': " + e.what());
    }
  };
  auto t0 = Clock::now();
  stage("embedding");
  fitting(0, [&] { a.latent_train = a.embedder->fit_transform(rows.y, rows.starts); });
  a.activity_train = rows.activity;
  a.latent_dim = a.latent_train.cols();
  if (a.latent_train.rows() != a.frames || !a.latent_train.allFinite()) {
    throw Error("embedder '" + a.components[0].plugin + "' for activity '" + name + "' returned a " +
                std::to_string(a.latent_train.rows()) + " x " + std::to_string(a.latent_train.cols()) +
                " embedding (expected " + std::to_string(a.frames) + " finite rows)");
  }
  rep.seconds_embed = seconds_since(t0);
  if (const ReportsFit* reports = capability<ReportsFit>(*a.embedder)) a.embedding_report = reports->fit_report();

  t0 = Clock::now();
  stage("pose regression");
  fitting(1, [&] { fit_distinct(*a.pose_regressor, a.latent_train, rows.y); });
  rep.seconds_pose = seconds_since(t0);

  // Sensor regression on the rows whose sensors are complete (training sensors are virtual and
  // complete unless the recording has dropouts).
  t0 = Clock::now();
  stage("sensor regression");
  const std::vector<Eigen::Index> complete = complete_rows(rows.s);
  if (complete.size() < 2) {
    throw Error("activity '" + name + "': fewer than 2 training frames have a complete sensor observation");
  }
  Eigen::MatrixXd xs(complete.size(), a.latent_dim), ss(complete.size(), rows.s.cols());
  for (std::size_t k = 0; k < complete.size(); ++k) {
    xs.row(k) = a.latent_train.row(complete[k]);
    ss.row(k) = rows.s.row(complete[k]);
  }
  fitting(2, [&] { fit_distinct(*a.sensor_regressor, xs, ss); });
  rep.seconds_sensor = seconds_since(t0);

  if (chooses(ctx.config, Role::PoseReadout, config_activity)) {
    t0 = Clock::now();
    stage("pose readout");
    a.components.resize(6);
    a.pose_readout =
        make_component<Regressor>(ctx, Role::PoseReadout, config_activity, a.components[5], readout_forced);
    Eigen::MatrixXd xs_s(complete.size(), (options.readout_latent() ? a.latent_dim : 0) + rows.s.cols());
    Eigen::MatrixXd ys(complete.size(), rows.y.cols());
    if (options.readout_latent()) xs_s << xs, ss;
    else xs_s = ss;
    for (std::size_t k = 0; k < complete.size(); ++k) ys.row(k) = rows.y.row(complete[k]);
    const int k = options.readout_pooled() ? options.readout_frame_step : 1;
    fitting(5, [&] { fit_distinct(*a.pose_readout, every_kth(xs_s, k), every_kth(ys, k)); });
    rep.seconds_readout = seconds_since(t0);
  }

  t0 = Clock::now();
  stage("prior");
  fitting(3, [&] { a.prior->fit(a.latent_train); });
  rep.seconds_prior = seconds_since(t0);
  t0 = Clock::now();
  stage("dynamics");
  fitting(4, [&] { a.dynamics->fit(a.latent_train, rows.starts); });
  rep.seconds_dynamics = seconds_since(t0);

  a.var_x = column_variance(a.latent_train);
  a.var_y = column_variance(rows.y);
  a.var_s_data = column_variance(ss);
  a.var_s_residual = column_variance(ss - a.sensor_regressor->predict(xs));

  rep.latent_dim = a.latent_dim;
  rep.embedding_report = a.embedding_report;
  collect_fit_values(*a.pose_regressor, "pose_regressor", rep.bandwidths);
  collect_fit_values(*a.sensor_regressor, "sensor_regressor", rep.bandwidths);
  collect_fit_values(*a.prior, "prior", rep.bandwidths);
  if (a.pose_readout) collect_fit_values(*a.pose_readout, "pose_readout", rep.bandwidths);
  if (ctx.log && ctx.progress) *ctx.log << "\r\x1b[K" << std::flush;
  return a;
}

// The observation-history feature of every gathered row of `rows` (gather(set, -1, frame_step)),
// built per recording at the full frame rate (offsets count frames of the stream) and thinned like
// gather(). rows.s itself for the current frame alone.
Eigen::MatrixXd history_rows(const TrainingSet& set, const data::ObservationHistory& history, int frame_step,
                             const Rows& rows) {
  if (history.is_current_only()) return rows.s;
  Eigen::MatrixXd z(rows.s.rows(), rows.s.cols() * static_cast<Eigen::Index>(history.size()));
  Eigen::Index at = 0;
  for (const data::Recording& rec : set.recordings) {
    if (rec.poses.rows() == 0) continue;
    const Eigen::MatrixXd f = history.features(rec.sensors);
    for (Eigen::Index i = 0; i < f.rows(); i += frame_step, ++at) z.row(at) = f.row(i);
  }
  return z;
}

// A grouped kernel sum's training rows: the complete rows of the feature z, their poses and
// their current readings, and the group of every k-th of them (k: the kernel sum's frame step).
struct GroupedRows {
  Eigen::MatrixXd z, y, current;
  std::vector<Eigen::Index> source;  // the row of the feature z (before dropping) of each row
  std::vector<int> groups;
  Eigen::VectorXd group_rows;
};

GroupedRows grouped_rows(const Eigen::MatrixXd& z, const Rows& rows, const Eigen::MatrixXd& current, int k,
                         bool global, std::size_t activities) {
  const std::vector<Eigen::Index> complete = complete_rows(z);
  GroupedRows g;
  g.source = complete;
  g.z.resize(complete.size(), z.cols());
  g.y.resize(complete.size(), rows.y.cols());
  g.current.resize(complete.size(), current.cols());
  for (std::size_t r = 0; r < complete.size(); ++r) {
    g.z.row(r) = z.row(complete[r]);
    g.y.row(r) = rows.y.row(complete[r]);
    g.current.row(r) = current.row(complete[r]);
  }
  for (std::size_t r = 0; r < complete.size(); r += static_cast<std::size_t>(k))
    g.groups.push_back(global ? 0 : rows.activity[complete[r]]);
  g.group_rows = Eigen::VectorXd::Zero(global ? 1 : static_cast<Eigen::Index>(activities));
  for (int a : g.groups) g.group_rows[a] += 1;
  return g;
}

// Tunes the [pose_readout] plugin as configured on (z -> y) and returns the parameters that fix
// its scalar bandwidth (SDK capability SharedBandwidth), and the bandwidth in `h`. `what` names
// the kernel sum in messages.
std::map<std::string, std::string> tune_shared_bandwidth(const TrainContext& ctx, const Eigen::MatrixXd& z,
                                                         const Eigen::MatrixXd& y, const std::string& what,
                                                         double& h) {
  ComponentRecord tuning;
  std::shared_ptr<Regressor> probe = make_component<Regressor>(ctx, Role::PoseReadout, "", tuning);
  const SharedBandwidth* shared = capability<SharedBandwidth>(*probe);
  if (!shared) {
    throw Error(what + ": the [pose_readout] plugin '" + tuning.plugin +
                "' has no shared bandwidth (SDK capability SharedBandwidth) to fix for every activity "
                "(nadaraya_watson has)");
  }
  fit_distinct(*probe, z, y);
  const std::optional<double> tuned = shared->scalar_bandwidth();
  if (!tuned) {
    std::string settings;
    for (const auto& [key, value] : shared->scalar_bandwidth_parameters())
      settings += (settings.empty() ? "" : ", ") + key + " = " + value;
    throw Error(what + ": the [pose_readout] bandwidth came out per dimension; set " + settings +
                " under [pose_readout] (one bandwidth is what the activities can share)");
  }
  h = *tuned;
  return shared->fixed_bandwidth_parameters(*tuned);
}

// readout_bandwidth = pooled: tunes the [pose_readout] plugin as configured on every activity's
// frames (s -> y, the pooled direct regression), takes its bandwidth, and fits the pooled
// readout with that bandwidth fixed and the frames grouped by manifold (fit_grouped). Since
// every readout then shares the bandwidth, the tracker can weight the activities by its own
// posterior in one kernel sum (pose_estimate = readout_bayes). Returns the parameters that fix
// the bandwidth for the per-activity readouts. With [train] evidence_history, also the
// density-only evidence kernel sum (CompoundModel::evidence_density), tuned the same way on its
// own feature.
std::map<std::string, std::string> train_pooled_readout(const TrainingSet& set, const TrainContext& ctx,
                                                        const TrainOptions& options, bool global,
                                                        CompoundModel& model, TrainReport& rep) {
  const auto t0 = Clock::now();
  if (ctx.log) *ctx.log << "training the pooled readout and its bandwidth\n" << std::flush;
  const Rows rows = gather(set, -1, options.frame_step);
  const int k = options.readout_frame_step;
  const std::size_t activities = set.activities.size();
  model.readout_history = options.readout_history;
  const GroupedRows g =
      grouped_rows(history_rows(set, options.readout_history, options.frame_step, rows), rows, rows.s, k, global, activities);
  const std::string what = "[train] readout_bandwidth = pooled";
  double h = 0;
  const std::map<std::string, std::string> forced = tune_shared_bandwidth(ctx, g.z, g.y, what, h);
  model.pooled_readout = make_component<Regressor>(ctx, Role::PoseReadout, "", model.pooled_readout_record, forced);
  model.pooled_readout_record.role = "pooled_readout";
  model.pooled_group_rows = g.group_rows;
  // [train] sensor_readout: the grouped fit's outputs are [y, s_t] (the bandwidth above was tuned
  // on the pose alone).
  model.pooled_sensor_outputs = options.sensor_readout;
  Eigen::MatrixXd outputs;
  if (options.sensor_readout) {
    outputs.resize(g.y.rows(), g.y.cols() + g.current.cols());
    outputs << g.y, g.current;
  }
  std::vector<Eigen::Index> fitted;  // the rows of every_kth(g.z, k) in the pooled readout's fit order
  try {
    fit_distinct(*model.pooled_readout, every_kth(g.z, k), every_kth(options.sensor_readout ? outputs : g.y, k),
                 &g.groups, &fitted);
  } catch (const std::exception& e) {
    throw Error(what + ": the [pose_readout] plugin '" + model.pooled_readout_record.plugin +
                "' failed to fit the grouped pooled readout: " + e.what());
  }
  rep.readout_bandwidth = h;
  if (options.evidence_history) {
    // The density evidence: the same frames on the evidence feature; only the groups' kernel
    // masses are read, so the output is one constant column (the cheapest the sums allow), or
    // s_t with evidence_sensor_readout (the reference of the evidence's own calibration).
    model.evidence_history = *options.evidence_history;
    const int ek = options.evidence_frame_step;
    const GroupedRows e = grouped_rows(history_rows(set, model.evidence_history, options.frame_step, rows), rows,
                                       rows.s, ek, global, activities);
    const std::string ewhat = "[train] evidence_history = " + model.evidence_history.to_string();
    if (options.evidence_truncation > 0) {  // refused before the tuning's time is spent
      const ComponentChoice choice = component(ctx.config, Role::PoseReadout, "");
      const auto& specs = ctx.registry.info(choice.plugin).parameters;
      if (std::none_of(specs.begin(), specs.end(), [](const ParameterSpec& p) { return p.name == "truncation_radius"; }))
        throw Error("[train] evidence_truncation = " + format_real(options.evidence_truncation) +
                    ": the [pose_readout] plugin '" + choice.plugin +
                    "' has no truncation_radius to set for the evidence density (nadaraya_watson has); use 0");
    }
    double he = 0;
    std::map<std::string, std::string> eforced = tune_shared_bandwidth(ctx, e.z, e.y, ewhat, he);
    rep.evidence_bandwidth = he;
    if (options.readout_product) {
      // The readout product: the feature's columns after the readout's for every pooled readout
      // row, in its fit order (NaN where the row's evidence feature is incomplete), and the
      // bandwidth just tuned on the whole feature.
      const ReweightedGroupSums* reweighted = capability<ReweightedGroupSums>(*model.pooled_readout);
      if (!reweighted)
        throw Error("[train] readout_product: the [pose_readout] plugin '" + model.pooled_readout_record.plugin +
                    "' cannot reweigh its group sums per row (SDK capability ReweightedGroupSums; nadaraya_watson "
                    "can)");
      const Eigen::MatrixXd ef = history_rows(set, model.evidence_history, options.frame_step, rows);
      const Eigen::Index extra = ef.cols() - g.z.cols();
      if (reweighted->training_rows() != static_cast<Eigen::Index>(fitted.size()))
        throw Error("[train] readout_product: the pooled readout kept " + std::to_string(reweighted->training_rows()) +
                    " of the " + std::to_string(fitted.size()) +
                    " rows it was given; its rows cannot be matched to their features");
      model.readout_product_bandwidth = he;
      model.readout_product_features.resize(extra, static_cast<Eigen::Index>(fitted.size()));
      model.readout_product_group_rows = Eigen::VectorXd::Zero(g.group_rows.size());
      for (std::size_t r = 0; r < fitted.size(); ++r) {
        const auto thinned = static_cast<std::size_t>(fitted[r]) * static_cast<std::size_t>(k);
        auto col = model.readout_product_features.col(static_cast<Eigen::Index>(r));
        col = ef.row(g.source[thinned]).tail(extra).transpose();
        if (col.allFinite()) model.readout_product_group_rows[g.groups[static_cast<std::size_t>(fitted[r])]] += 1;
      }
      for (Eigen::Index a = 0; a < model.readout_product_group_rows.size(); ++a)
        if (!(model.readout_product_group_rows[a] > 0))
          throw Error("[train] readout_product: activity '" +
                      (global ? std::string("all") : set.activities[static_cast<std::size_t>(a)]) +
                      "' has no pooled readout row with a complete " + model.evidence_history.to_string() + " feature");
      if (options.evidence_kernel == TrainOptions::EvidenceKernel::Product) {
        // The activity's density is the readout product: no density of its own.
        model.evidence_product = true;
        model.evidence_group_rows = model.readout_product_group_rows;
        rep.seconds_pooled_readout = seconds_since(t0);
        return forced;
      }
    }
    if (options.evidence_truncation > 0) eforced["truncation_radius"] = format_real(options.evidence_truncation);
    model.evidence_density =
        make_component<Regressor>(ctx, Role::PoseReadout, "", model.evidence_density_record, eforced);
    model.evidence_density_record.role = "evidence_density";
    model.evidence_group_rows = e.group_rows;
    for (Eigen::Index a = 0; a < e.group_rows.size(); ++a)
      if (!(e.group_rows[a] > 0))
        throw Error(ewhat + ": activity '" + (global ? std::string("all") : set.activities[static_cast<std::size_t>(a)]) +
                    "' keeps no complete training row at evidence_frame_step = " + std::to_string(ek) +
                    " (its density would be empty); lower [train] evidence_frame_step");
    const Eigen::MatrixXd ez = every_kth(e.z, ek);
    try {
      model.evidence_sensor_outputs = options.evidence_sensor_readout;
      fit_distinct(*model.evidence_density, ez,
                   options.evidence_sensor_readout ? every_kth(e.current, ek) : Eigen::MatrixXd::Zero(ez.rows(), 1),
                   &e.groups);
    } catch (const std::exception& ex) {
      throw Error(ewhat + ": the [pose_readout] plugin '" + model.evidence_density_record.plugin +
                  "' failed to fit the grouped evidence density: " + ex.what());
    }
  }
  rep.seconds_pooled_readout = seconds_since(t0);
  return forced;
}

}  // namespace

CompoundModel train_compound_model(const TrainingSet& set, const TrainContext& ctx, const TrainOptions& options,
                                   bool global, TrainReport* report) {
  set.validate();
  const auto t_start = Clock::now();
  TrainReport local;
  TrainReport& rep = report ? *report : local;
  rep = {};

  CompoundModel model;
  model.activities = set.activities;
  model.global_manifold = global;
  model.pose_dim = set.recordings.front().poses.cols();
  model.sensor_dim = set.recordings.front().sensors.cols();
  model.sensor_columns = set.sensor_columns;

  StandingPoseOptions sp;
  sp.lead_frames = options.standing_lead_frames;
  sp.activities = options.standing_activities;
  StandingPoseResult standing = standing_pose(set.recordings, sp);
  model.standing_pose = standing.pose;
  rep.standing_used = standing.used;
  rep.standing_rejected = standing.rejected;

  const int count = global ? 1 : static_cast<int>(set.activities.size());
  ForcedParameters readout_forced;
  if (options.readout_pooled() && chooses(ctx.config, Role::PoseReadout, "")) {
    readout_forced = train_pooled_readout(set, ctx, options, global, model, rep);
  }
  for (int m = 0; m < count; ++m) {
    const std::string name = global ? std::string("all") : set.activities[m];
    if (ctx.log) {
      *ctx.log << "training " << (global ? "global manifold" : "activity") << " " << (m + 1) << "/" << count << ": "
               << name << (ctx.progress ? "" : "\n") << std::flush;
      if (ctx.progress) *ctx.log << "\n";
    }
    ManifoldReport mrep;
    model.manifolds.push_back(train_manifold(set, ctx, global ? -1 : m, name, options, readout_forced, mrep));
    rep.manifolds.push_back(std::move(mrep));
  }
  rep.seconds_total = seconds_since(t_start);
  return model;
}

std::string TrainReport::brief() const {
  Eigen::Index frames = 0;
  for (const auto& m : manifolds) frames += m.frames;
  char buf[160];
  std::snprintf(buf, sizeof buf, "trained %zu manifold(s) on %lld frames in %.1f s; y0 from %zu clip(s), %zu rejected",
                manifolds.size(), static_cast<long long>(frames), seconds_total, standing_used.size(),
                standing_rejected.size());
  return buf;
}

std::string TrainReport::full() const {
  std::ostringstream out;
  char buf[256];
  for (const auto& m : manifolds) {
    std::snprintf(buf, sizeof buf,
                  "%-20s %6lld frames  d_x=%lld  time: embed %.2fs pose %.2fs sensor %.2fs prior %.2fs dynamics %.2fs",
                  m.name.c_str(), static_cast<long long>(m.frames), static_cast<long long>(m.latent_dim),
                  m.seconds_embed, m.seconds_pose, m.seconds_sensor, m.seconds_prior, m.seconds_dynamics);
    out << buf;
    if (m.seconds_readout > 0) {
      std::snprintf(buf, sizeof buf, " readout %.2fs", m.seconds_readout);
      out << buf;
    }
    out << "\n";
    if (!m.embedding_report.empty()) out << "    embedding: " << m.embedding_report << "\n";
    for (const auto& [k, v] : m.bandwidths) out << "    " << k << " = " << v << "\n";
  }
  if (seconds_pooled_readout > 0) {
    if (evidence_bandwidth > 0)
      std::snprintf(buf, sizeof buf, "pooled readout bandwidth %.4g, evidence density bandwidth %.4g, tuned and fitted in %.2f s\n",
                    readout_bandwidth, evidence_bandwidth, seconds_pooled_readout);
    else
      std::snprintf(buf, sizeof buf, "pooled readout bandwidth %.4g, tuned and fitted in %.2f s\n",
                    readout_bandwidth, seconds_pooled_readout);
    out << buf;
  }
  out << brief() << "\n";
  return out.str();
}

}  // namespace manitrack::engine
