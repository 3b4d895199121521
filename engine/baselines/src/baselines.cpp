#include "manitrack/baselines/baselines.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ostream>
#include <sstream>
#include <variant>

#include "manitrack/baselines/temporal_lookup.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/registry.hpp"
#include "manitrack/sdk/error.hpp"
#include "manitrack/sdk/capabilities.hpp"
#include "text_lines.hpp"

namespace manitrack::baselines {
namespace {


// Training frames as archive matrices (the archive stores column-major MatrixXd).
void put_frames(StateArchive& a, const SensorIndex::RowMatrix& sensors, const Eigen::MatrixXd& poses,
                const Eigen::VectorXi& activity) {
  a.put("sensors", Eigen::MatrixXd(sensors));
  a.put("poses", poses);
  a.put("activity_of_row", Eigen::MatrixXd(activity.cast<double>()));
}

StackedFrames get_frames(const StateArchive& a, std::size_t activities) {
  StackedFrames f;
  f.sensors = a.get_matrix("sensors");
  f.poses = a.get_matrix("poses");
  const Eigen::MatrixXd& labels = a.get_matrix("activity_of_row");
  if (f.poses.rows() != f.sensors.rows() || labels.rows() != f.sensors.rows() || labels.cols() != 1)
    throw Error("state of '" + a.plugin + "': sensors (" + std::to_string(f.sensors.rows()) + " rows), poses (" +
                std::to_string(f.poses.rows()) + ") and activity_of_row (" + std::to_string(labels.rows()) + " x " +
                std::to_string(labels.cols()) + ") disagree; the model file is corrupt.");
  f.activity = labels.col(0).cast<int>();
  if (f.activity.size() > 0 && (f.activity.minCoeff() < 0 || f.activity.maxCoeff() >= static_cast<int>(activities)))
    throw Error("state of '" + a.plugin + "': an activity index is outside 0.." + std::to_string(activities - 1) +
                "; the model file is corrupt.");
  return f;
}

// The distinct rows of the index's row-major points (engine::unique_rows works on MatrixXd).
std::vector<Eigen::Index> unique_rows(const SensorIndex::RowMatrix& m) { return engine::unique_rows(Eigen::MatrixXd(m)); }

void check_query(const std::string& method, const Eigen::Ref<const Eigen::VectorXd>& s, Eigen::Index expected) {
  if (s.size() != expected)
    throw Error(method + ": a sensor frame has " + std::to_string(s.size()) + " values, the model was trained on " +
                std::to_string(expected) + "; the sensor set differs from the training data.");
  for (Eigen::Index i = 0; i < s.size(); ++i)
    if (std::isinf(s[i]))
      throw Error(method + ": sensor value " + std::to_string(i) + " is infinite; use NaN for a missing value.");
}

}  // namespace

StackedFrames stack_frames(const engine::TrainingSet& set) {
  set.validate();
  Eigen::Index total = 0;
  for (const auto& r : set.recordings) total += r.sensors.rows();
  const Eigen::Index ds = set.recordings.front().sensors.cols();
  const Eigen::Index dy = set.recordings.front().poses.cols();
  StackedFrames f;
  f.sensors.resize(total, ds);
  f.poses.resize(total, dy);
  f.activity.resize(total);
  Eigen::Index row = 0;
  for (std::size_t r = 0; r < set.recordings.size(); ++r) {
    const auto& rec = set.recordings[r];
    for (Eigen::Index t = 0; t < rec.sensors.rows(); ++t) {
      if (!rec.sensors.row(t).allFinite()) {
        ++f.dropped;
        continue;
      }
      f.sensors.row(row) = rec.sensors.row(t);
      f.poses.row(row) = rec.poses.row(t);
      f.activity[row] = set.activity_of[r];
      ++row;
    }
  }
  if (row == 0)
    throw Error("baselines: every training frame has a missing sensor value; nothing to index.");
  f.sensors.conservativeResize(row, ds);
  f.poses.conservativeResize(row, dy);
  f.activity.conservativeResize(row);
  return f;
}

// ---------------------------------------------------------------- nearest_neighbour

NearestNeighbour::NearestNeighbour(std::vector<std::string> activities, std::vector<std::string> sensor_columns,
                                   StackedFrames frames)
    : activities_(std::move(activities)),
      sensor_columns_(std::move(sensor_columns)),
      index_(std::move(frames.sensors)),
      poses_(std::move(frames.poses)),
      activity_(std::move(frames.activity)) {}

std::unique_ptr<NearestNeighbour> NearestNeighbour::train(const engine::TrainingSet& set) {
  return std::make_unique<NearestNeighbour>(set.activities, set.sensor_columns, stack_frames(set));
}

void NearestNeighbour::step(const Eigen::Ref<const Eigen::VectorXd>& s, engine::FrameEstimate& out) {
  check_query(kName, s, index_.dim());
  const Eigen::Index row = index_.nearest(s.data());
  out.latent.resize(0);
  out.reinitialised = false;
  if (row < 0) {  // every value missing: no information, no guess
    out.activity = -1;
    out.confidence = 0;
    out.pose = Eigen::VectorXd::Constant(poses_.cols(), std::nan(""));
    return;
  }
  out.activity = activity_[row];
  out.confidence = 1;
  out.pose = poses_.row(row).transpose();
}

void NearestNeighbour::save(StateArchive& archive) const {
  archive.plugin = kName;
  archive.state_version = kStateVersion;
  archive.put("activities", join_lines(activities_));
  archive.put("sensor_columns", join_lines(sensor_columns_));
  put_frames(archive, index_.points(), poses_, activity_);
}

std::unique_ptr<NearestNeighbour> NearestNeighbour::load(const StateArchive& archive) {
  archive.require_version(kName, kStateVersion);
  std::vector<std::string> activities = split_lines(archive.get_string("activities"));
  StackedFrames frames = get_frames(archive, activities.size());
  return std::make_unique<NearestNeighbour>(std::move(activities), split_lines(archive.get_string("sensor_columns")),
                                            std::move(frames));
}

// ---------------------------------------------------------------- direct_regression

DirectRegression::RegressorChoice DirectRegression::choice_from(const engine::Config& config) {
  RegressorChoice choice;
  for (const auto& [key, entry] : config.section("direct_regression")) {
    if (key == "regressor") {
      choice.plugin = entry.value;
    } else if (key == "activity") {
      if (entry.value != "nearest")
        throw Error(engine::location(entry) + ": [direct_regression] activity = '" + entry.value +
                    "' is not supported; expected 'nearest' (the activity of the nearest training frame).");
    } else {
      choice.parameters[key] = entry.value;
    }
  }
  return choice;
}

std::shared_ptr<Regressor> DirectRegression::make_regressor(const std::string& context) const {
  if (registry_ == nullptr)
    throw Error("direct_regression: no plugin registry to create '" + choice_.plugin + "' from.");
  return registry_->create<Regressor>(choice_.plugin, choice_.parameters, context);
}

std::unique_ptr<DirectRegression> DirectRegression::train(const engine::TrainingSet& set,
                                                          const RegressorChoice& choice,
                                                          const engine::PluginRegistry& registry, std::ostream* log) {
  std::unique_ptr<DirectRegression> out(new DirectRegression());
  out->activities_ = set.activities;
  out->sensor_columns_ = set.sensor_columns;
  out->choice_ = choice;
  out->registry_ = &registry;
  // One bandwidth for all twelve sensor angles (they share units and noise level): measured on
  // bandai-10 take 6, noisy, LOO-tuned per-dimension bandwidths give 5.22 deg / 25.2 mm, one
  // scalar LOO bandwidth 4.84 deg / 24.0 mm (docs/results.md). A regressor with the SDK capability
  // SharedBandwidth is asked for its scalar-bandwidth settings; the config may override each.
  {
    const std::shared_ptr<Regressor> probe = out->make_regressor("[direct_regression] sensors -> pose");
    if (const SharedBandwidth* shared = capability<SharedBandwidth>(*probe)) {
      for (const auto& [key, value] : shared->scalar_bandwidth_parameters()) out->choice_.parameters.emplace(key, value);
    }
  }
  StackedFrames frames = stack_frames(set);
  out->poses_ = std::move(frames.poses);
  out->activity_ = std::move(frames.activity);
  out->index_ = std::make_unique<SensorIndex>(std::move(frames.sensors));
  out->full_mask_ = (std::uint64_t{1} << out->index_->dim()) - 1;
  out->regressor_ = out->make_regressor("[direct_regression] sensors -> pose");
  const auto start = std::chrono::steady_clock::now();
  // Clean virtual sensors can repeat a sensor vector exactly (a held frame in the mocap);
  // leave-one-out bandwidth selection collapses on such pairs, so the regressor sees each
  // sensor vector once (its first occurrence). The nearest-neighbour index keeps every row.
  const std::vector<Eigen::Index> unique = unique_rows(out->index_->points());
  const Eigen::Index duplicates = out->index_->points().rows() - static_cast<Eigen::Index>(unique.size());
  if (duplicates == 0) {
    out->regressor_->fit(out->index_->points(), out->poses_);
  } else {
    Eigen::MatrixXd X(static_cast<Eigen::Index>(unique.size()), out->index_->dim());
    Eigen::MatrixXd Y(static_cast<Eigen::Index>(unique.size()), out->poses_.cols());
    for (std::size_t i = 0; i < unique.size(); ++i) {
      X.row(static_cast<Eigen::Index>(i)) = out->index_->points().row(unique[i]);
      Y.row(static_cast<Eigen::Index>(i)) = out->poses_.row(unique[i]);
    }
    out->regressor_->fit(X, Y);
  }
  if (log) {
    *log << "direct_regression: " << choice.plugin << " fitted on " << out->poses_.rows() << " frames ("
         << out->index_->dim() << " sensor values -> " << out->poses_.cols() << " pose values) in "
         << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() << " s"
         << (frames.dropped ? ", " + std::to_string(frames.dropped) + " frames with missing values left out" : "")
         << (duplicates ? ", " + std::to_string(duplicates) + " repeated sensor vectors left out" : "");
    // What the plugin reports of its fit (capability ReportsFit), e.g. its bandwidths.
    if (const ReportsFit* reports = capability<ReportsFit>(*out->regressor_)) {
      for (const FitValue& v : reports->fit_values()) {
        *log << "; " << v.name << " =";
        for (Eigen::Index i = 0; i < v.values.size(); ++i) *log << " " << v.values[i];
      }
    }
    *log << "\n";
  }
  return out;
}

const Regressor& DirectRegression::regressor_for(std::uint64_t mask) const {
  if (mask == full_mask_) return *regressor_;
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = partial_.find(mask);
  if (it != partial_.end()) return *it->second;
  std::vector<Eigen::Index> columns;
  for (Eigen::Index d = 0; d < index_->dim(); ++d)
    if (mask >> d & 1u) columns.push_back(d);
  SensorIndex::RowMatrix projected(index_->points().rows(), static_cast<Eigen::Index>(columns.size()));
  for (std::size_t c = 0; c < columns.size(); ++c) projected.col(c) = index_->points().col(columns[c]);
  // Fewer columns repeat more often: each distinct vector once, as in train().
  const std::vector<Eigen::Index> unique = unique_rows(projected);
  Eigen::MatrixXd X(static_cast<Eigen::Index>(unique.size()), projected.cols());
  Eigen::MatrixXd Y(static_cast<Eigen::Index>(unique.size()), poses_.cols());
  for (std::size_t i = 0; i < unique.size(); ++i) {
    X.row(static_cast<Eigen::Index>(i)) = projected.row(unique[i]);
    Y.row(static_cast<Eigen::Index>(i)) = poses_.row(unique[i]);
  }
  std::shared_ptr<Regressor> r = make_regressor("[direct_regression] sensors -> pose, dropout pattern");
  r->fit(X, Y);
  return *partial_.emplace(mask, std::move(r)).first->second;
}

void DirectRegression::step(const Eigen::Ref<const Eigen::VectorXd>& s, engine::FrameEstimate& out) {
  check_query(kName, s, index_->dim());
  out.latent.resize(0);
  out.reinitialised = false;
  const Eigen::Index nearest = index_->nearest(s.data());
  if (nearest < 0) {
    out.activity = -1;
    out.confidence = 0;
    out.pose = Eigen::VectorXd::Constant(poses_.cols(), std::nan(""));
    return;
  }
  out.activity = activity_[nearest];
  out.confidence = 1;
  std::uint64_t mask = 0;
  Eigen::Index present = 0;
  for (Eigen::Index d = 0; d < s.size(); ++d)
    if (!std::isnan(s[d])) {
      mask |= std::uint64_t{1} << d;
      ++present;
    }
  const Regressor& r = regressor_for(mask);
  query_.resize(1, present);
  for (Eigen::Index d = 0, c = 0; d < s.size(); ++d)
    if (mask >> d & 1u) query_(0, c++) = s[d];
  prediction_.resize(1, poses_.cols());
  r.predict(query_, prediction_);
  out.pose = prediction_.row(0).transpose();
}

void DirectRegression::save(StateArchive& archive) const {
  archive.plugin = kName;
  archive.state_version = kStateVersion;
  archive.put("activities", join_lines(activities_));
  archive.put("sensor_columns", join_lines(sensor_columns_));
  archive.put("regressor_plugin", choice_.plugin);
  std::string params;
  for (const auto& [k, v] : choice_.parameters) params += k + "=" + v + "\n";
  archive.put("regressor_parameters", params);
  put_frames(archive, index_->points(), poses_, activity_);
  StateArchive inner;
  regressor_->save(inner);
  const std::string version =
      registry_ && registry_->has(choice_.plugin) ? registry_->info(choice_.plugin).version : std::string();
  engine::put_nested(archive, "regressor", inner, version);
}

std::unique_ptr<DirectRegression> DirectRegression::load(const StateArchive& archive,
                                                         const engine::PluginRegistry& registry) {
  archive.require_version(kName, kStateVersion);
  std::unique_ptr<DirectRegression> out(new DirectRegression());
  out->activities_ = split_lines(archive.get_string("activities"));
  out->sensor_columns_ = split_lines(archive.get_string("sensor_columns"));
  out->choice_.plugin = archive.get_string("regressor_plugin");
  for (const std::string& line : split_lines(archive.get_string("regressor_parameters"))) {
    const auto eq = line.find('=');
    if (eq == std::string::npos)
      throw Error("state of 'direct_regression': regressor parameter line '" + line +
                  "' is not key=value; the model file is corrupt.");
    out->choice_.parameters[line.substr(0, eq)] = line.substr(eq + 1);
  }
  out->registry_ = &registry;
  StackedFrames frames = get_frames(archive, out->activities_.size());
  out->poses_ = std::move(frames.poses);
  out->activity_ = std::move(frames.activity);
  out->index_ = std::make_unique<SensorIndex>(std::move(frames.sensors));
  out->full_mask_ = (std::uint64_t{1} << out->index_->dim()) - 1;
  out->regressor_ = out->make_regressor("[direct_regression] sensors -> pose (loaded)");
  out->regressor_->load(engine::get_nested(archive, "regressor"));
  if (out->regressor_->input_dim() != out->index_->dim() || out->regressor_->output_dim() != out->poses_.cols())
    throw Error("state of 'direct_regression': the stored regressor maps " +
                std::to_string(out->regressor_->input_dim()) + " -> " + std::to_string(out->regressor_->output_dim()) +
                " values, the stored frames " + std::to_string(out->index_->dim()) + " -> " +
                std::to_string(out->poses_.cols()) + "; the model file is corrupt.");
  return out;
}

// ---------------------------------------------------------------- method table

// [direct_regression]: the baseline's own keys plus those of the regressor plugin it names.
static void direct_regression_section(const engine::Config& config, const engine::PluginRegistry& registry,
                                      std::vector<engine::SectionSpec>& sections) {
  if (!config.has_section("direct_regression")) return;
  engine::SectionSpec spec{"direct_regression",
                           {{"regressor", ParameterType::String, "nadaraya_watson", "regressor plugin sensors -> pose", {}},
                            {"activity", ParameterType::String, "nearest", "how the activity is chosen", {"nearest"}}},
                           "the direct-regression baseline"};
  const auto chosen = config.get("direct_regression", "regressor");
  const std::string plugin = chosen ? chosen->value : std::string("nadaraya_watson");
  if (registry.has(plugin)) {
    for (const auto& p : registry.info(plugin).parameters) spec.parameters.push_back(p);
  }
  sections.push_back(std::move(spec));
}

void register_baseline_methods() {
  engine::register_method(engine::MethodEntry{
      NearestNeighbour::kName,
      "closest training sensor vector (exact kd-tree search, missing values left out) -> its pose and activity",
      [](const engine::TrainingSet& set, const engine::TrainContext&) -> std::unique_ptr<engine::Estimator> {
        return NearestNeighbour::train(set);
      },
      [](const StateArchive& archive, const engine::PluginRegistry&) -> std::unique_ptr<engine::Estimator> {
        return NearestNeighbour::load(archive);
      }});
  engine::register_method(engine::MethodEntry{
      DirectRegression::kName,
      "Nadaraya-Watson regression sensors -> pose (LOO bandwidth); activity of the nearest training frame",
      [](const engine::TrainingSet& set, const engine::TrainContext& context) -> std::unique_ptr<engine::Estimator> {
        return DirectRegression::train(set, DirectRegression::choice_from(context.config), context.registry,
                                       context.log);
      },
      [](const StateArchive& archive, const engine::PluginRegistry& registry) -> std::unique_ptr<engine::Estimator> {
        return DirectRegression::load(archive, registry);
      },
      direct_regression_section});
  engine::register_method(engine::MethodEntry{
      TemporalLookup::kName,
      "kNN pose on a history of sensor frames; activity by nearest label, majority vote or an activity HMM",
      [](const engine::TrainingSet& set, const engine::TrainContext& context) -> std::unique_ptr<engine::Estimator> {
        return TemporalLookup::train(set, TemporalLookupOptions::from(context.config), context.log);
      },
      [](const StateArchive& archive, const engine::PluginRegistry&) -> std::unique_ptr<engine::Estimator> {
        return TemporalLookup::load(archive);
      },
      [](const engine::Config& config, const engine::PluginRegistry&, std::vector<engine::SectionSpec>& sections) {
        if (config.has_section("temporal_lookup")) sections.push_back(TemporalLookupOptions::section());
      }});
}

}  // namespace manitrack::baselines
