#include "manitrack/baselines/temporal_lookup.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <ostream>
#include <sstream>

#include "manitrack/baselines/baselines.hpp"
#include "manitrack/sdk/error.hpp"
#include "text_lines.hpp"

namespace manitrack::baselines {
namespace {

constexpr const char* kSection = "temporal_lookup";

std::string where(const engine::Config& config, const std::string& key) {
  const auto e = config.get(kSection, key);
  return e ? engine::location(*e) + ": [temporal_lookup] " + key : "[temporal_lookup] " + key;
}


// log Σ_i exp(-d_i / 2h²) over the given squared distances.
double log_kernel_sum(const double* squared, std::size_t n, double h) {
  if (n == 0) return -INFINITY;
  const double c = -0.5 / (h * h);
  double top = -INFINITY;
  for (std::size_t i = 0; i < n; ++i) top = std::max(top, c * squared[i]);
  double sum = 0;
  for (std::size_t i = 0; i < n; ++i) sum += std::exp(c * squared[i] - top);
  return top + std::log(sum);
}

// Majority label of `labels` (-1 entries ignored); ties go to the label of `prefer` if it is
// among the tied, else the smallest index. -1 when no label is given.
int majority(const int* labels, std::size_t n, int prefer, std::vector<int>& counts) {
  std::fill(counts.begin(), counts.end(), 0);
  for (std::size_t i = 0; i < n; ++i)
    if (labels[i] >= 0) ++counts[static_cast<std::size_t>(labels[i])];
  int best = -1, best_count = 0;
  for (std::size_t a = 0; a < counts.size(); ++a)
    if (counts[a] > best_count) best = static_cast<int>(a), best_count = counts[a];
  if (prefer >= 0 && best >= 0 && counts[static_cast<std::size_t>(prefer)] == best_count) best = prefer;
  return best;
}

}  // namespace

// ---------------------------------------------------------------- options

engine::SectionSpec TemporalLookupOptions::section() {
  return {kSection,
          {{"offsets", ParameterType::String, "0",
            "frame offsets of the history feature, e.g. '0,-4,-8' (causal) or '-6,0,6' (centred, offline), and "
            "direction items dL (the unit direction of s_t - s_t-L, e.g. '0,-4,-8,d8')", {}},
           {"k", ParameterType::Int, "10", "neighbours averaged (weights 1/distance) for the pose; 1 = nearest", {}},
           {"activity", ParameterType::String, "nearest", "nearest label, majority vote over a window, or an HMM",
            {"nearest", "vote", "hmm"}},
           {"vote_window", ParameterType::Int, "15", "frames of the majority vote (activity = vote)", {}},
           {"vote_centred", ParameterType::Bool, "false", "vote over a window centred on the frame (offline)", {}},
           {"hmm_stay", ParameterType::Real, "0.999", "probability that the activity stays from one frame to the next",
            {}},
           {"hmm_neighbours", ParameterType::Int, "30", "nearest training frames per activity in its kernel density",
            {}},
           {"hmm_bandwidth", ParameterType::Real, "5", "Gaussian kernel bandwidth of the activity densities (degrees)",
            {}},
           {"hmm_pass", ParameterType::String, "forward", "forward (causal) or forward_backward (offline)",
            {"forward", "forward_backward"}},
           {"self_calibration", ParameterType::String, "none",
            "estimate the test stream's mounting offsets online from the residual to the neighbours' training "
            "readings (neighbours; needs offset 0), as [tracker] self_calibration does",
            {"none", "neighbours"}},
           {"self_calibration_halflife", ParameterType::Real, "34",
            "self_calibration: half-life of the forgetting mean of the residuals, frames", {}},
           {"self_calibration_prior", ParameterType::Real, "20",
            "self_calibration: pseudo-frames of zero offset in the mean", {}},
           {"self_calibration_clip", ParameterType::Real, "20",
            "self_calibration: a frame's residual is clipped to +-this (observation units)", {}}},
          "the temporal lookup baselines (kNN on a history feature; activity by vote or HMM)"};
}

TemporalLookupOptions TemporalLookupOptions::from(const engine::Config& config) {
  const ParameterValues v = engine::section_values(config, section());
  TemporalLookupOptions o;
  o.history = data::ObservationHistory::parse(v.get_string("offsets"), where(config, "offsets"));
  const auto int_in = [&](const std::string& key, long long lo, long long hi) {
    const long long x = v.get_int(key);
    if (x < lo || x > hi)
      throw Error(where(config, key) + " = " + std::to_string(x) + ": expected an integer in " + std::to_string(lo) +
                  ".." + std::to_string(hi) + ".");
    return static_cast<int>(x);
  };
  o.k = int_in("k", 1, 1000);
  const std::string a = v.get_string("activity");
  o.activity = a == "vote" ? Activity::Vote : a == "hmm" ? Activity::Hmm : Activity::Nearest;
  o.vote_window = int_in("vote_window", 1, 100000);
  o.vote_centred = v.get_bool("vote_centred");
  o.hmm_stay = v.get_real("hmm_stay");
  if (!(o.hmm_stay > 0 && o.hmm_stay < 1))
    throw Error(where(config, "hmm_stay") + " = " + v.get_string("hmm_stay") + ": expected a probability in (0, 1).");
  o.hmm_neighbours = int_in("hmm_neighbours", 1, 100000);
  o.hmm_bandwidth = v.get_real("hmm_bandwidth");
  if (!(o.hmm_bandwidth > 0) || !std::isfinite(o.hmm_bandwidth))
    throw Error(where(config, "hmm_bandwidth") + " = " + v.get_string("hmm_bandwidth") +
                ": expected a positive bandwidth in the observation's units (degrees).");
  o.hmm_smooth = v.get_string("hmm_pass") == "forward_backward";
  o.self_calibration = v.get_string("self_calibration") == "neighbours";
  const auto real_in = [&](const std::string& key, bool zero_ok, const char* what) {
    const double x = v.get_real(key);
    if (!std::isfinite(x) || x < 0 || (x == 0 && !zero_ok))
      throw Error(where(config, key) + " = " + v.get_string(key) + ": expected " + what + ".");
    return x;
  };
  o.calibration.halflife = real_in("self_calibration_halflife", false, "a positive number of frames");
  o.calibration.prior = real_in("self_calibration_prior", true, "a number of pseudo-frames >= 0");
  o.calibration.clip = real_in("self_calibration_clip", false, "a positive bound in the observation's units");
  const auto& offs = o.history.offsets();
  if (o.self_calibration && std::find(offs.begin(), offs.end(), 0) == offs.end())
    throw Error(where(config, "self_calibration") + " = neighbours: the reference is the neighbours' reading of the "
                "current frame, so [temporal_lookup] offsets must include 0 (they are " + o.history.to_string() + ").");
  return o;
}

bool TemporalLookupOptions::causal() const {
  if (!history.causal()) return false;
  if (activity == Activity::Vote && vote_centred) return false;
  if (activity == Activity::Hmm && hmm_smooth) return false;
  return true;
}

std::string TemporalLookupOptions::describe() const {
  std::ostringstream o;
  o << "offsets " << history.to_string() << ", k " << k << ", activity ";
  switch (activity) {
    case Activity::Nearest: o << "nearest"; break;
    case Activity::Vote: o << "vote over " << vote_window << (vote_centred ? " centred" : " past") << " frames"; break;
    case Activity::Hmm:
      o << "hmm (stay " << hmm_stay << ", " << hmm_neighbours << " neighbours, h " << hmm_bandwidth << ", "
        << (hmm_smooth ? "forward-backward" : "forward") << ")";
      break;
  }
  if (self_calibration)
    o << ", self-calibrated (half-life " << calibration.halflife << ", prior " << calibration.prior << ", clip "
      << calibration.clip << ")";
  o << (causal() ? ", causal" : ", offline");
  return o.str();
}

// ---------------------------------------------------------------- training

std::unique_ptr<TemporalLookup> TemporalLookup::train(const engine::TrainingSet& set, TemporalLookupOptions options,
                                                      std::ostream* log) {
  set.validate();
  const auto start = std::chrono::steady_clock::now();
  std::unique_ptr<TemporalLookup> out(new TemporalLookup());
  out->options_ = std::move(options);
  out->activities_ = set.activities;
  out->sensor_columns_ = set.sensor_columns;
  out->sensor_dim_ = set.recordings.front().sensors.cols();
  if (out->sensor_dim_ * static_cast<Eigen::Index>(out->options_.history.size()) > 63)
    throw Error("temporal_lookup: " + std::to_string(out->options_.history.size()) + " history blocks (offsets and "
                "direction items) of " + std::to_string(out->sensor_dim_) + " sensor values make a feature of more "
                "than 63 values; use fewer.");
  // Per recording: the history feature of every frame (clamped at the recording's edges), kept
  // when complete.
  Eigen::Index total = 0;
  for (const auto& r : set.recordings) total += r.sensors.rows();
  const Eigen::Index dz = out->sensor_dim_ * static_cast<Eigen::Index>(out->options_.history.size());
  SensorIndex::RowMatrix z(total, dz);
  out->poses_.resize(total, set.recordings.front().poses.cols());
  out->activity_.resize(total);
  Eigen::Index row = 0, dropped = 0;
  for (std::size_t r = 0; r < set.recordings.size(); ++r) {
    const auto& rec = set.recordings[r];
    const Eigen::MatrixXd f = out->options_.history.features(rec.sensors);
    for (Eigen::Index t = 0; t < f.rows(); ++t) {
      if (!f.row(t).allFinite()) {
        ++dropped;
        continue;
      }
      z.row(row) = f.row(t);
      out->poses_.row(row) = rec.poses.row(t);
      out->activity_[row] = set.activity_of[r];
      ++row;
    }
  }
  if (row == 0) throw Error("temporal_lookup: every training feature has a missing sensor value; nothing to index.");
  z.conservativeResize(row, dz);
  out->poses_.conservativeResize(row, out->poses_.cols());
  out->activity_.conservativeResize(row);
  out->index_ = std::make_unique<SensorIndex>(std::move(z));
  out->build_indices();
  if (log)
    *log << "temporal_lookup: " << out->options_.describe() << "; " << row << " training features of " << dz
         << " values" << (dropped ? " (" + std::to_string(dropped) + " with missing values left out)" : "") << " in "
         << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() << " s\n";
  return out;
}

void TemporalLookup::build_indices() {
  per_activity_.clear();
  log_count_.assign(activities_.size(), -INFINITY);
  if (options_.activity == TemporalLookupOptions::Activity::Hmm) {
    for (std::size_t a = 0; a < activities_.size(); ++a) {
      std::vector<Eigen::Index> rows;
      for (Eigen::Index i = 0; i < activity_.size(); ++i)
        if (activity_[i] == static_cast<int>(a)) rows.push_back(i);
      if (rows.empty()) {  // an activity without frames has no density: never chosen
        per_activity_.push_back(nullptr);
        continue;
      }
      SensorIndex::RowMatrix z(static_cast<Eigen::Index>(rows.size()), index_->dim());
      for (std::size_t i = 0; i < rows.size(); ++i) z.row(static_cast<Eigen::Index>(i)) = index_->points().row(rows[i]);
      per_activity_.push_back(std::make_unique<SensorIndex>(std::move(z)));
      log_count_[a] = std::log(static_cast<double>(rows.size()));
    }
  }
  if (options_.causal()) buffer_ = data::HistoryBuffer(options_.history, sensor_dim_);
  feature_.resize(index_->dim());
  evidence_.resize(static_cast<Eigen::Index>(activities_.size()));
  hmm_ = engine::ActivityHmm(static_cast<int>(activities_.size()), options_.hmm_stay);
  const std::size_t k = static_cast<std::size_t>(std::max(options_.k, options_.hmm_neighbours));
  rows_.resize(k);
  dist_.resize(k);
  // The frame blocks come first in a feature (direction items after them), so offset 0's index
  // among the offsets is its block's index.
  const auto& offs = options_.history.offsets();
  const auto zero = std::find(offs.begin(), offs.end(), 0);
  current_block_ = zero == offs.end() ? -1 : static_cast<Eigen::Index>(zero - offs.begin());
  if (options_.self_calibration && current_block_ < 0)
    throw Error("temporal_lookup: self_calibration = neighbours reads the neighbours' current frame, so the offsets "
                "must include 0 (they are " + options_.history.to_string() + ").");
  calibration_ = data::SelfCalibration(sensor_dim_, options_.calibration);
  calibrated_.resize(sensor_dim_);
  reference_.resize(sensor_dim_);
}

// ---------------------------------------------------------------- per frame

void TemporalLookup::lookup(const double* z, engine::FrameEstimate& out, double* reference) const {
  out.latent.resize(0);
  out.reinitialised = false;
  const std::size_t found = index_->nearest_k(z, static_cast<std::size_t>(options_.k), rows_.data(), dist_.data());
  Eigen::Map<Eigen::VectorXd> ref(reference, reference ? sensor_dim_ : 0);
  // The neighbours' training reading of the current frame: its block of their features.
  const auto reading = [&](std::size_t i) {
    return index_->points().row(rows_[i]).segment(current_block_ * sensor_dim_, sensor_dim_).transpose();
  };
  if (found == 0) {  // every value missing: no information, no guess
    out.activity = -1;
    out.confidence = 0;
    out.pose = Eigen::VectorXd::Constant(poses_.cols(), std::nan(""));
    ref.setConstant(std::nan(""));
    return;
  }
  out.activity = activity_[rows_[0]];
  out.confidence = 1;
  out.pose.resize(poses_.cols());
  if (dist_[0] <= 0 || found == 1) {  // an exact match (or k = 1) alone, as scikit-learn does
    out.pose = poses_.row(rows_[0]).transpose();
    if (reference) ref = reading(0);
    return;
  }
  out.pose.setZero();
  if (reference) ref.setZero();
  double total = 0;
  for (std::size_t i = 0; i < found; ++i) {
    const double w = 1.0 / std::sqrt(dist_[i]);
    out.pose += w * poses_.row(rows_[i]).transpose();
    if (reference) ref += w * reading(i);
    total += w;
  }
  out.pose /= total;
  if (reference) ref /= total;
}

void TemporalLookup::log_evidence(const double* z, Eigen::Ref<Eigen::VectorXd> out) const {
  for (std::size_t a = 0; a < per_activity_.size(); ++a) {
    const Eigen::Index ai = static_cast<Eigen::Index>(a);
    if (!per_activity_[a]) {
      out[ai] = -INFINITY;
      continue;
    }
    const std::size_t found = per_activity_[a]->nearest_k(z, static_cast<std::size_t>(options_.hmm_neighbours),
                                                          rows_.data(), dist_.data());
    out[ai] = found ? log_kernel_sum(dist_.data(), found, options_.hmm_bandwidth) - log_count_[a] : -INFINITY;
  }
}

void TemporalLookup::reset(std::uint64_t) {
  buffer_.reset();
  calibration_.reset();
  hmm_.reset();
  recent_labels_.assign(static_cast<std::size_t>(options_.vote_window), -1);
  frames_ = 0;
}

void TemporalLookup::decide_causal(const double* z, engine::FrameEstimate& out) {
  switch (options_.activity) {
    case TemporalLookupOptions::Activity::Nearest:
      break;
    case TemporalLookupOptions::Activity::Vote: {
      recent_labels_[static_cast<std::size_t>(frames_ % options_.vote_window)] = out.activity;
      const std::size_t have = static_cast<std::size_t>(std::min<long long>(frames_ + 1, options_.vote_window));
      std::vector<int> counts(activities_.size());
      // The ring's first `have` slots hold the last `have` labels (in some order).
      const int current = out.activity;
      out.activity = majority(recent_labels_.data(), have, current, counts);
      out.confidence = out.activity >= 0 ? counts[static_cast<std::size_t>(out.activity)] / static_cast<double>(have) : 0;
      break;
    }
    case TemporalLookupOptions::Activity::Hmm: {
      log_evidence(z, evidence_);
      const Eigen::VectorXd& b = hmm_.forward(evidence_);
      Eigen::Index best = 0;
      out.confidence = b.maxCoeff(&best);
      out.activity = static_cast<int>(best);
      break;
    }
  }
  ++frames_;
}

void TemporalLookup::step(const Eigen::Ref<const Eigen::VectorXd>& s, engine::FrameEstimate& out) {
  if (!options_.causal())
    throw Error("temporal_lookup (" + options_.describe() +
                ") uses future frames and cannot run frame by frame; run it on a recorded sequence.");
  if (s.size() != sensor_dim_)
    throw Error("temporal_lookup: a sensor frame has " + std::to_string(s.size()) + " values, the model was trained on " +
                std::to_string(sensor_dim_) + ".");
  if (!options_.self_calibration) {
    buffer_.push(s, feature_);
    lookup(feature_.data(), out);
    decide_causal(feature_.data(), out);
    return;
  }
  calibration_.apply(s, calibrated_);  // NaN (missing) stays NaN
  buffer_.push(calibrated_, feature_);
  lookup(feature_.data(), out, reference_.data());
  decide_causal(feature_.data(), out);
  calibration_.update(s, reference_);
}

void TemporalLookup::estimate_sequence(const Eigen::Ref<const Eigen::MatrixXd>& sensors, std::uint64_t seed,
                                       std::vector<engine::FrameEstimate>& out) {
  if (options_.causal()) {  // exactly the online estimates
    engine::Estimator::estimate_sequence(sensors, seed, out);
    return;
  }
  if (sensors.cols() != sensor_dim_)
    throw Error("temporal_lookup: the sequence has " + std::to_string(sensors.cols()) +
                " sensor columns, the model was trained on " + std::to_string(sensor_dim_) + ".");
  const Eigen::Index n = sensors.rows();
  out.resize(static_cast<std::size_t>(n));
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  RowMatrix z;
  if (!options_.self_calibration) {
    z = options_.history.features(sensors);
    for (Eigen::Index t = 0; t < n; ++t) lookup(z.row(t).data(), out[static_cast<std::size_t>(t)]);
  } else {
    // Forward order: frame t's feature reads past frames as they were calibrated at their own
    // time and the future ones with the current offsets; then frame t's residual enters the
    // estimate. Edges clamp as ObservationHistory::features does.
    z.resize(n, index_->dim());
    data::HistoryBuffer history = data::HistoryBuffer::for_recording(options_.history, sensor_dim_);
    calibration_.reset();
    for (Eigen::Index t = 0; t < n; ++t) {
      calibration_.apply(sensors.row(t).transpose(), calibrated_);
      history.push(calibrated_, sensors, &calibration_, feature_);
      z.row(t) = feature_.transpose();
      lookup(z.row(t).data(), out[static_cast<std::size_t>(t)], reference_.data());
      calibration_.update(sensors.row(t).transpose(), reference_);
    }
  }
  switch (options_.activity) {
    case TemporalLookupOptions::Activity::Nearest:
      break;
    case TemporalLookupOptions::Activity::Vote: {
      std::vector<int> labels(static_cast<std::size_t>(n)), counts(activities_.size());
      for (Eigen::Index t = 0; t < n; ++t) labels[static_cast<std::size_t>(t)] = out[static_cast<std::size_t>(t)].activity;
      const Eigen::Index w = options_.vote_window;
      for (Eigen::Index t = 0; t < n; ++t) {
        const Eigen::Index begin = options_.vote_centred ? std::max<Eigen::Index>(0, t - w / 2)
                                                         : std::max<Eigen::Index>(0, t - w + 1);
        const Eigen::Index end = options_.vote_centred ? std::min<Eigen::Index>(n, begin + w) : t + 1;
        auto& e = out[static_cast<std::size_t>(t)];
        e.activity = majority(labels.data() + begin, static_cast<std::size_t>(end - begin), labels[t], counts);
        e.confidence = e.activity >= 0 ? counts[static_cast<std::size_t>(e.activity)] / double(end - begin) : 0;
      }
      break;
    }
    case TemporalLookupOptions::Activity::Hmm: {
      Eigen::MatrixXd ev(n, static_cast<Eigen::Index>(activities_.size()));
      Eigen::VectorXd row(ev.cols());
      for (Eigen::Index t = 0; t < n; ++t) {
        log_evidence(z.row(t).data(), row);
        ev.row(t) = row.transpose();
      }
      const Eigen::MatrixXd p = options_.hmm_smooth ? hmm_.smooth(ev) : hmm_.filter(ev);
      for (Eigen::Index t = 0; t < n; ++t) {
        Eigen::Index best = 0;
        auto& e = out[static_cast<std::size_t>(t)];
        e.confidence = p.row(t).maxCoeff(&best);
        e.activity = static_cast<int>(best);
      }
      break;
    }
  }
}

// ---------------------------------------------------------------- state

void TemporalLookup::save(StateArchive& archive) const {
  archive.plugin = kName;
  archive.state_version = kStateVersion;
  archive.put("activities", join_lines(activities_));
  archive.put("sensor_columns", join_lines(sensor_columns_));
  archive.put("sensor_dim", static_cast<std::int64_t>(sensor_dim_));
  archive.put("offsets", options_.history.to_string());
  Eigen::MatrixXd numbers(1, 7);
  numbers << options_.k, static_cast<int>(options_.activity), options_.vote_window, options_.vote_centred ? 1 : 0,
      options_.hmm_stay, options_.hmm_neighbours, options_.hmm_bandwidth;
  archive.put("options", numbers);
  archive.put("hmm_smooth", static_cast<std::int64_t>(options_.hmm_smooth ? 1 : 0));
  Eigen::MatrixXd calibration(1, 4);
  calibration << (options_.self_calibration ? 1 : 0), options_.calibration.halflife, options_.calibration.prior,
      options_.calibration.clip;
  archive.put("self_calibration", calibration);
  archive.put("features", Eigen::MatrixXd(index_->points()));
  archive.put("poses", poses_);
  archive.put("activity_of_row", Eigen::MatrixXd(activity_.cast<double>()));
}

std::unique_ptr<TemporalLookup> TemporalLookup::load(const StateArchive& archive) {
  archive.require_version(kName, kStateVersion);
  std::unique_ptr<TemporalLookup> out(new TemporalLookup());
  out->activities_ = split_lines(archive.get_string("activities"));
  out->sensor_columns_ = split_lines(archive.get_string("sensor_columns"));
  out->sensor_dim_ = static_cast<Eigen::Index>(archive.get_int("sensor_dim"));
  out->options_.history = data::ObservationHistory::parse(archive.get_string("offsets"), "state of 'temporal_lookup'");
  const Eigen::MatrixXd& n = archive.get_matrix("options");
  if (n.size() != 7 || !n.allFinite() || n(0) < 1 || n(1) < 0 || n(1) > 2 || n(2) < 1 || n(4) <= 0 || n(4) >= 1 ||
      n(5) < 1 || n(6) <= 0)
    throw Error("state of 'temporal_lookup': the stored options are out of range; the model file is corrupt.");
  out->options_.k = static_cast<int>(n(0));
  out->options_.activity = static_cast<TemporalLookupOptions::Activity>(static_cast<int>(n(1)));
  out->options_.vote_window = static_cast<int>(n(2));
  out->options_.vote_centred = n(3) != 0;
  out->options_.hmm_stay = n(4);
  out->options_.hmm_neighbours = static_cast<int>(n(5));
  out->options_.hmm_bandwidth = n(6);
  out->options_.hmm_smooth = archive.get_int("hmm_smooth") != 0;
  if (archive.has("self_calibration")) {  // absent in files written before self-calibration: off
    const Eigen::MatrixXd& c = archive.get_matrix("self_calibration");
    const auto& offs = out->options_.history.offsets();
    if (c.size() != 4 || !c.allFinite() || (c(0) != 0 && c(0) != 1) || c(1) <= 0 || c(2) < 0 || c(3) <= 0 ||
        (c(0) == 1 && std::find(offs.begin(), offs.end(), 0) == offs.end()))
      throw Error("state of 'temporal_lookup': the stored self-calibration options are out of range; the model file "
                  "is corrupt.");
    out->options_.self_calibration = c(0) == 1;
    out->options_.calibration = {c(1), c(2), c(3)};
  }
  const Eigen::MatrixXd& z = archive.get_matrix("features");
  out->poses_ = archive.get_matrix("poses");
  const Eigen::MatrixXd& labels = archive.get_matrix("activity_of_row");
  if (z.rows() != out->poses_.rows() || labels.rows() != z.rows() || labels.cols() != 1 ||
      z.cols() != out->sensor_dim_ * static_cast<Eigen::Index>(out->options_.history.size()))
    throw Error("state of 'temporal_lookup': features, poses and labels disagree in size; the model file is corrupt.");
  out->activity_ = labels.col(0).cast<int>();
  if (out->activity_.size() > 0 &&
      (out->activity_.minCoeff() < 0 || out->activity_.maxCoeff() >= static_cast<int>(out->activities_.size())))
    throw Error("state of 'temporal_lookup': an activity index is out of range; the model file is corrupt.");
  out->index_ = std::make_unique<SensorIndex>(SensorIndex::RowMatrix(z));
  out->build_indices();
  return out;
}

}  // namespace manitrack::baselines
