#include "manitrack/engine/particle_filter.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "manitrack/sdk/error.hpp"

namespace manitrack::engine {
namespace {

using PoseEstimate = TrackerOptions::PoseEstimate;

constexpr double kNegInf = -std::numeric_limits<double>::infinity();
const double kLog2Pi = std::log(2.0 * M_PI);

}  // namespace

// ---------------------------------------------------------------------------------------------
// Construction

ParticleFilter::ParticleFilter(std::shared_ptr<const CompoundModel> model, TrackerOptions options)
    : model_(std::move(model)), options_(std::move(options)) {
  if (!model_ || model_->manifolds.empty()) throw Error("ParticleFilter: the model has no manifolds");
  options_.validate();
  m_ = static_cast<int>(model_->manifolds.size());
  n_ = options_.particles;
  if (n_ < m_) {
    throw Error("[tracker] particles: " + std::to_string(n_) + " particles cannot cover " + std::to_string(m_) +
                " activities; use at least one per activity (the paper uses 40 per activity)");
  }
  dx_ = model_->max_latent_dim();
  dy_ = model_->pose_dim;
  ds_ = model_->sensor_dim;

  // readout / readout_mixture read the per-activity readouts; readout_bayes only the pooled one
  // (whose input dimension d_s already says that it reads the observation alone).
  const bool use_readout = options_.pose_estimate == PoseEstimate::Readout || options_.pose_estimate == PoseEstimate::ReadoutMixture;
  if (use_readout && !model_->has_pose_readout()) {
    throw Error("[tracker] pose_estimate = " + TrackerOptions::name(options_.pose_estimate) + ", but the model has no pose_readout "
                "component (for every activity); train it with a [pose_readout] section, e.g. 'plugin = "
                "nadaraya_watson', or use pose_estimate = latent");
  }
  if (options_.pose_estimate == PoseEstimate::ReadoutBayes) {
    const Regressor* pooled = model_->pooled_readout.get();
    const Eigen::Index dz = ds_ * static_cast<Eigen::Index>(model_->readout_history.size());
    if (!pooled || pooled->group_count() != m_ || pooled->input_dim() != dz ||
        pooled->output_dim() != model_->pooled_output_dim()) {
      throw Error("[tracker] pose_estimate = readout_bayes, but the model has no pooled readout (grouped by its " +
                  std::to_string(m_) + " manifolds, sensors -> pose); train it with [train] readout_bandwidth = "
                  "pooled and readout_inputs = sensors (and a [pose_readout]); model files written before "
                  "manitrack 0.2 must be retrained");
    }
  }
  if (options_.pose_estimate == PoseEstimate::ReadoutBayes) {
    if (!model_->readout_history.causal() && options_.mode != TrackerOptions::Mode::Offline)
      throw Error("the model's readout history (" + model_->readout_history.to_string() + ") reads " +
                  std::to_string(model_->readout_history.future()) + " future frames: it tracks recorded sequences "
                  "only ([tracker] mode = offline); train with causal offsets ([train] readout_history <= 0) for "
                  "online use");
    history_ = data::HistoryBuffer::for_recording(model_->readout_history, ds_);
    feature_.resize(history_.feature_dim());
  }
  if (options_.self_calibration == TrackerOptions::SelfCalibration::Readout) {
    if (options_.pose_estimate != PoseEstimate::ReadoutBayes)
      throw Error("[tracker] self_calibration = readout: needs pose_estimate = readout_bayes (the sensor readout reads "
                  "the pooled readout's observation feature), or use self_calibration = filter");
    if (!model_->pooled_sensor_outputs)
      throw Error("[tracker] self_calibration = readout: the model's pooled readout does not give the sensor readings; "
                  "train it with [train] sensor_readout = true (and readout_bandwidth = pooled), or use "
                  "self_calibration = filter");
  }
  use_bank_ = options_.activity_model == TrackerOptions::ActivityModel::Bank;
  use_hmm_ = options_.activity_model == TrackerOptions::ActivityModel::Hmm || use_bank_;
  // The bank needs the per-activity kernel sums only for the density evidence and for the
  // offline pass (which reads the pose out again with the smoothed posterior); online without
  // the density its pose is one grouped kernel sum (bank_pose).
  // self_calibration = readout reads its reference from the same sums.
  reference_from_readout_ = options_.self_calibration == TrackerOptions::SelfCalibration::Readout;
  reference_from_evidence_ = options_.self_calibration == TrackerOptions::SelfCalibration::Evidence;
  need_group_sums_ = !use_bank_ || (options_.pose_estimate == PoseEstimate::ReadoutBayes &&
                                    (options_.hmm_evidence_weight > 0 || options_.mode == TrackerOptions::Mode::Offline ||
                                     reference_from_readout_));
  if (use_bank_) {
    if (n_ < 2 * m_)
      throw Error("[tracker] particles: activity_model = bank keeps its own particles on each of the " +
                  std::to_string(m_) + " manifolds; use at least 2 per activity, found " + std::to_string(n_));
    log_sensor_.setZero(n_);
    bank_w_.setZero(n_);
    bank_loglik_.setZero(m_);
    bank_fresh_.setZero(m_);
    bank_switch_.setZero(m_);
  }
  if (use_hmm_) {
    if (options_.pose_estimate == PoseEstimate::ReadoutBayes &&
        (model_->pooled_group_rows.size() != m_ || !(model_->pooled_group_rows.array() > 0).all()))
      throw Error("[tracker] activity_model = hmm needs the pooled readout's rows per activity, which this model "
                  "file does not hold (written before manitrack 0.3, or an activity without readout frames); "
                  "retrain it");
    hmm_ = ActivityHmm(m_, options_.hmm_stay);
    if (options_.pose_estimate == PoseEstimate::ReadoutBayes)
      log_group_rows_ = model_->pooled_group_rows.array().log().matrix();
    frame_.evidence.resize(m_);
    frame_.log_mass.resize(m_);
    // NaN until computed: with pose_kernel = product the pose columns are not accumulated.
    frame_.means.setConstant(m_, model_->pooled_output_dim(), std::numeric_limits<double>::quiet_NaN());
    frame_.latents.resize(m_, std::max<Eigen::Index>(1, model_->max_latent_dim()));
    // Each training embedding's centre, the latent of a manifold without particles (computed once:
    // after resampling most manifolds hold none, and the mean is over every training frame).
    latent_centres_.setZero(m_, frame_.latents.cols());
    for (int m = 0; m < m_; ++m) {
      const ActivityModel& a = model_->manifolds[m];
      if (a.latent_train.rows() > 0) latent_centres_.row(m).head(a.latent_dim) = a.latent_train.leftCols(a.latent_dim).colwise().mean();
    }
    frame_.raw_pose.resize(dy_);
    group_log_mass_.resize(1, m_);
    // The density evidence from the model's evidence density when it has one (the pose still
    // reads the pooled readout's feature).
    use_evidence_density_ = model_->has_evidence_density() && options_.hmm_evidence_weight > 0 &&
                            options_.pose_estimate == PoseEstimate::ReadoutBayes;
    // The readout product ([train] readout_product): for the pose (pose_kernel = product) and/or
    // as the activity's density (evidence_kernel = product), in the pooled readout's own search.
    pose_from_product_ = options_.pose_kernel == TrackerOptions::PoseKernel::Product;
    if (pose_from_product_ && (use_bank_ || options_.pose_estimate != PoseEstimate::ReadoutBayes))
      throw Error("[tracker] pose_kernel = product: reads the pose out of the HMM's group sums: needs activity_model = "
                  "hmm and pose_estimate = readout_bayes, or use pose_kernel = readout");
    if (pose_from_product_ && !model_->has_readout_product())
      throw Error("[tracker] pose_kernel = product: the model has no readout product; train it with [train] "
                  "readout_product = true (and an evidence_history such as 0,d8), or use pose_kernel = readout");
    if (pose_from_product_ || (use_evidence_density_ && model_->evidence_product)) {
      reweighted_ = capability<ReweightedGroupSums>(*model_->pooled_readout);
      const Eigen::Index lead = model_->pooled_readout->input_dim();
      const Eigen::Index extra = ds_ * static_cast<Eigen::Index>(model_->evidence_history.size()) - lead;
      if (!reweighted_ || model_->readout_product_features.cols() != reweighted_->training_rows() ||
          model_->readout_product_features.rows() != extra || model_->readout_product_group_rows.size() != m_)
        throw Error("[tracker] the model's readout product does not match its pooled readout and its history " +
                    model_->evidence_history.to_string() + "; retrain the model");
      product_lead_ = lead;
      const double h = options_.product_bandwidth_scale * model_->readout_product_bandwidth;
      product_scale_ = -0.5 / (h * h);
      if (!std::isfinite(product_scale_) || !(product_scale_ < 0))
        throw Error("[tracker] product_bandwidth_scale = " + std::to_string(options_.product_bandwidth_scale) +
                    " makes the readout product's bandwidth " + std::to_string(h) +
                    ", whose kernel cannot be evaluated; expected a bandwidth between 1e-150 and 1e150");
      // The product's sums are written into the frame (the pose and the offline pass read them).
      frame_.product_log_mass.resize(m_);
      frame_.product_means.setConstant(m_, model_->pooled_output_dim(), std::numeric_limits<double>::quiet_NaN());
    }
    use_evidence_history_ = use_evidence_density_ || reweighted_ != nullptr;
    if (use_evidence_history_) {
      evidence_history_ = data::HistoryBuffer::for_recording(model_->evidence_history, ds_);
      evidence_feature_.resize(evidence_history_.feature_dim());
    }
    if (use_evidence_density_ && model_->evidence_product) {
      log_evidence_rows_ = model_->evidence_group_rows.array().log().matrix();
    } else if (use_evidence_density_) {
      const Regressor& e = *model_->evidence_density;
      if (e.group_count() != m_ || e.input_dim() != ds_ * static_cast<Eigen::Index>(model_->evidence_history.size()) ||
          model_->evidence_group_rows.size() != m_ || e.output_dim() != (model_->evidence_sensor_outputs ? ds_ : 1))
        throw Error("[tracker] activity_model = " + std::string(use_bank_ ? "bank" : "hmm") +
                    ": the model's evidence density does not match its " + std::to_string(m_) +
                    " manifolds and its history " + model_->evidence_history.to_string() + "; retrain the model");
      evidence_obs_.resize(1, evidence_history_.feature_dim());
      evidence_log_mass_.resize(1, m_);
      evidence_means_.resize(m_, e.output_dim());
      log_evidence_rows_ = model_->evidence_group_rows.array().log().matrix();
    }
  }
  if (options_.pose_kernel == TrackerOptions::PoseKernel::Product && !use_hmm_)
    throw Error("[tracker] pose_kernel = product: reads the pose out of the HMM's group sums: needs activity_model = "
                "hmm, or use pose_kernel = readout");
  // evidence_calibration = own applies where the evidence density is read (an ablation that turns
  // the density off, e.g. activity_model = particles, leaves nothing to calibrate); it needs the
  // density's sensor readout.
  own_evidence_calibration_ =
      options_.evidence_calibration == TrackerOptions::EvidenceCalibration::Own && use_evidence_density_;
  if (own_evidence_calibration_ && model_->evidence_product)
    throw Error("[tracker] evidence_calibration = own: the model's activity density is the readout product ([train] "
                "evidence_kernel = product), whose s_t part is the pooled readout's query, calibrated by "
                "self_calibration; use evidence_calibration = shared");
  if (own_evidence_calibration_ && !model_->evidence_sensor_outputs)
    throw Error("[tracker] evidence_calibration = own: the model's evidence density gives no sensor readings; train "
                "it with [train] evidence_sensor_readout = true, or use evidence_calibration = shared");
  if (reference_from_evidence_ &&
      (!use_evidence_density_ ||
       !(model_->evidence_product ? model_->pooled_sensor_outputs : model_->evidence_sensor_outputs)))
    throw Error("[tracker] self_calibration = evidence: needs a model trained with [train] evidence_history and "
                "evidence_sensor_readout = true, read by activity_model = hmm or bank with hmm_evidence_weight > 0 "
                "and pose_estimate = readout_bayes; or use self_calibration = readout");
  const bool residual = options_.sensor_covariance == TrackerOptions::SensorCovariance::Residual;
  const double floor2 = options_.sensor_std_floor * options_.sensor_std_floor;
  terms_.resize(m_);
  for (int m = 0; m < m_; ++m) {
    const ActivityModel& a = model_->manifolds[m];
    if (!a.pose_regressor || !a.sensor_regressor || !a.prior || !a.dynamics) {
      throw Error("ParticleFilter: manifold '" + a.name + "' lacks a fitted component");
    }
    if (a.pose_regressor->output_dim() != dy_ || a.sensor_regressor->output_dim() != ds_) {
      throw Error("ParticleFilter: manifold '" + a.name + "' maps to " +
                  std::to_string(a.pose_regressor->output_dim()) + " pose / " +
                  std::to_string(a.sensor_regressor->output_dim()) + " sensor dims, the model has " +
                  std::to_string(dy_) + " / " + std::to_string(ds_));
    }
    if (use_readout) {
      const Eigen::Index latent_in = a.readout_latent_dim(ds_);
      if ((latent_in != 0 && latent_in != a.latent_dim) || a.pose_readout->output_dim() != dy_) {
        throw Error("ParticleFilter: manifold '" + a.name + "': pose_readout maps " +
                    std::to_string(a.pose_readout->input_dim()) + " -> " +
                    std::to_string(a.pose_readout->output_dim()) + " dims, expected d_s = " + std::to_string(ds_) +
                    " or d_x + d_s = " + std::to_string(a.latent_dim + ds_) + " -> d_y = " + std::to_string(dy_));
      }
    }
    Terms& t = terms_[m];
    Eigen::ArrayXd vs = (residual ? a.var_s_residual : a.var_s_data).array() * options_.sensor_covariance_scale;
    vs = vs.max(floor2).max(1e-12);  // a constant training column would give 1/0
    t.sensor_inv_var = vs.inverse();
    t.sensor_log_var = vs.log() + kLog2Pi;
    Eigen::ArrayXd vy = a.var_y.array().max(1e-12);
    Eigen::ArrayXd vsm = vy * options_.smoothness_covariance_scale;
    t.smooth_inv_var = vsm.inverse();
    t.smooth_log_norm = -0.5 * (vsm.log() + kLog2Pi).sum();
    Eigen::ArrayXd vsw = vy * options_.switch_covariance_scale;
    t.switch_inv_var = vsw.inverse();
    t.switch_log_norm = options_.switch_prior == TrackerOptions::SwitchPrior::Literal ? -0.5 * (vsw.log() + kLog2Pi).sum() : 0.0;
  }

  for (int m = 0; m < m_; ++m) {
    const long long g = options_.switch_grid;
    if (model_->manifolds[m].latent_dim == 3 && g * g * g > TrackerOptions::kMaxSwitchNodes3d)
      throw Error("[tracker] switch_grid: " + std::to_string(g) + " would tabulate manifold '" +
                  model_->manifolds[m].name + "' (d_x = 3) on " + std::to_string(g * g * g) +
                  " nodes (" + std::to_string(g * g * g * 8 / (1 << 20)) + " MiB); expected at most 128 for 3-D "
                  "manifolds (or 0 = exact)");
  }

  x_.setZero(n_, dx_);
  x_next_.setZero(n_, dx_);
  manifold_.assign(n_, 0);
  manifold_next_.assign(n_, 0);
  offset_.assign(m_ + 1, 0);
  logw_.setZero(n_);
  weights_.setConstant(n_, 1.0 / n_);
  switch_prob_.setZero(n_);
  pred_s_.setZero(n_, ds_);
  pred_y_.setZero(n_, dy_);
  log_prior_.setZero(n_);
  acc_a_.setZero(n_);
  acc_b_.setZero(n_);
  ancestor_.assign(n_, 0);
  switched_.assign(n_, 0);
  target_.assign(n_, 0);
  count_switch_.assign(m_, 0);
  count_stay_.assign(m_, 0);
  cursor_switch_.assign(m_, 0);
  cursor_stay_.assign(m_, 0);
  order_.resize(n_);
  votes_.assign(m_, 0);
  vote_weight_.assign(m_, 0.0);
  obs_.setZero(ds_);
  obs_mask_.setZero(ds_);
  completed_.setZero(ds_);
  previous_pose_.setZero(dy_);
  latent_est_.setZero(dx_);
  readout_in_.setZero(1, dx_ + ds_);
  mass_.setZero(m_);
  mixture_x_.setZero(dx_);
  mixture_y_.setZero(1, dy_);
  readout_obs_.setZero(1, ds_);
  group_weight_.setZero(m_);
  calibrated_obs_.setZero(ds_);
  sensor_reference_.setZero(ds_);
  pooled_out_.setZero(1, model_->pooled_output_dim());
  combined_pose_.setZero(dy_);
  if (reference_from_readout_ && !use_hmm_) {  // the vote's readout_bayes pose from the group sums
    frame_.log_mass.resize(m_);
    frame_.means.resize(m_, model_->pooled_output_dim());
    group_log_mass_.resize(1, m_);
  }
  calibration_ = data::SelfCalibration(
      ds_, {options_.self_calibration_halflife, options_.self_calibration_prior, options_.self_calibration_clip});
  evidence_calibration_ = calibration_;
  evidence_input_.setZero(ds_);
  offsets_.setZero(ds_);
  evidence_offsets_.setZero(ds_);
  evidence_reference_.setZero(ds_);
  for (int m = 0; m < m_; ++m) tabulate_switching(m);
  reset(1);
}

void ParticleFilter::tabulate_switching(int m) {
  const ActivityModel& a = model_->manifolds[m];
  Terms& t = terms_[m];
  const int g = options_.switch_grid;
  if (g != 0 && a.latent_dim == 3 && a.latent_train.rows() > 0) return tabulate_switching_3d(m);
  if (g == 0 || a.latent_dim != 2 || a.latent_train.rows() == 0) return;
  const Eigen::RowVector2d lo = a.latent_train.colwise().minCoeff(), hi = a.latent_train.colwise().maxCoeff();
  const Eigen::RowVector2d margin = 0.1 * (hi - lo).cwiseMax(1e-9);
  t.lo0 = lo[0] - margin[0];
  t.lo1 = lo[1] - margin[1];
  t.step0 = (hi[0] - lo[0] + 2 * margin[0]) / (g - 1);
  t.step1 = (hi[1] - lo[1] + 2 * margin[1]) / (g - 1);
  Eigen::MatrixXd nodes(static_cast<Eigen::Index>(g) * g, 2);
  for (int i = 0; i < g; ++i)
    for (int j = 0; j < g; ++j) nodes.row(static_cast<Eigen::Index>(i) * g + j) << t.lo0 + i * t.step0, t.lo1 + j * t.step1;
  // A model keeps the tables its trackers made (and its file stores them): f_x->y on the grid
  // is then not evaluated again.
  SwitchingTables* cache = model_->switching_tables.get();
  if (cache && cache->find(m, g, t.switch_inv_var, t.switch_table)) return;
  const Eigen::MatrixXd fy = a.pose_regressor->predict(nodes);
  t.switch_table.resize(g, g);
  for (int i = 0; i < g; ++i) {
    for (int j = 0; j < g; ++j) {
      const Eigen::Index r = static_cast<Eigen::Index>(i) * g + j;
      t.switch_table(i, j) =
          ((fy.row(r).transpose() - model_->standing_pose).array().square() * t.switch_inv_var).sum();
    }
  }
  if (cache) cache->add({m, g, t.switch_inv_var.matrix(), t.switch_table});
}

// The 3-D table: the same box and margin as in 2-D, G nodes a dimension, filled lazily. A 3-D
// embedding is a curved sheet in its bounding box, so most of the box is far from the training
// data, where f_x->y is a far-field kernel sum (the kd-tree path of a grid regressor): filling
// all G^3 nodes at G = 64 took ~70 s of CPU per filter for bandai-10's 10 activities, while the
// particles visit a small part of the box. So a node is evaluated when a particle first lands in
// a cell it bounds (one batch of pose regressions per manifold and frame), and kept. A node's
// value does not depend on when it is filled (for a regressor whose prediction of a row does not
// depend on the other rows of the batch, as nadaraya_watson's), so the table is the eagerly
// filled one. It is not kept in the model's SwitchingTables (whose file format holds G x G
// tables), and it costs G^3 doubles per 3-D manifold from construction on.
void ParticleFilter::tabulate_switching_3d(int m) {
  const ActivityModel& a = model_->manifolds[m];
  Terms& t = terms_[m];
  const Eigen::Index g = options_.switch_grid;
  const auto latent = a.latent_train.leftCols(3);
  const Eigen::RowVector3d lo = latent.colwise().minCoeff(), hi = latent.colwise().maxCoeff();
  const Eigen::RowVector3d margin = 0.1 * (hi - lo).cwiseMax(1e-9);
  t.lo0 = lo[0] - margin[0];
  t.lo1 = lo[1] - margin[1];
  t.lo2 = lo[2] - margin[2];
  t.step0 = (hi[0] - lo[0] + 2 * margin[0]) / static_cast<double>(g - 1);
  t.step1 = (hi[1] - lo[1] + 2 * margin[1]) / static_cast<double>(g - 1);
  t.step2 = (hi[2] - lo[2] + 2 * margin[2]) / static_cast<double>(g - 1);
  t.volume_nodes = g;
  t.switch_volume.assign(static_cast<std::size_t>(g * g * g), std::nan(""));  // NaN: not evaluated yet
}

namespace {

// Bilinear interpolation of a G x G switching table at latent point (x0, x1), clamped to its box.
double interpolate_table(const Eigen::MatrixXd& table, double lo0, double lo1, double step0, double step1, double x0,
                         double x1) {
  const Eigen::Index g = table.rows();
  const double u = std::clamp((x0 - lo0) / step0, 0.0, static_cast<double>(g - 1));
  const double v = std::clamp((x1 - lo1) / step1, 0.0, static_cast<double>(g - 1));
  const Eigen::Index i = std::min<Eigen::Index>(static_cast<Eigen::Index>(u), g - 2);
  const Eigen::Index j = std::min<Eigen::Index>(static_cast<Eigen::Index>(v), g - 2);
  const double fu = u - i, fv = v - j;
  return (1 - fu) * ((1 - fv) * table(i, j) + fv * table(i, j + 1)) +
         fu * ((1 - fv) * table(i + 1, j) + fv * table(i + 1, j + 1));
}

// A point's cell in a G x G x G table ((i G + j) G + k), clamped to its box: the flat index of
// its lower corner and the position inside the cell, each in [0, 1].
struct VolumeCell {
  Eigen::Index base = 0;
  double f[3] = {0, 0, 0};
};
VolumeCell locate_volume(Eigen::Index g, const double lo[3], const double step[3], const double x[3]) {
  VolumeCell c;
  Eigen::Index idx[3];
  for (int d = 0; d < 3; ++d) {
    const double u = std::clamp((x[d] - lo[d]) / step[d], 0.0, static_cast<double>(g - 1));
    idx[d] = std::min<Eigen::Index>(static_cast<Eigen::Index>(u), g - 2);
    c.f[d] = u - static_cast<double>(idx[d]);
  }
  c.base = (idx[0] * g + idx[1]) * g + idx[2];
  return c;
}
// Flat offset of corner q (bit 2: +i, bit 1: +j, bit 0: +k) from the lower corner.
Eigen::Index corner_offset(Eigen::Index g, int q) { return ((q >> 2) & 1) * g * g + ((q >> 1) & 1) * g + (q & 1); }
// Trilinear blend of the 8 corner values (indexed as corner_offset's q).
double blend_volume(const double v[8], const double f[3]) {
  const double near = (1 - f[1]) * ((1 - f[2]) * v[0] + f[2] * v[1]) + f[1] * ((1 - f[2]) * v[2] + f[2] * v[3]);
  const double far = (1 - f[1]) * ((1 - f[2]) * v[4] + f[2] * v[5]) + f[1] * ((1 - f[2]) * v[6] + f[2] * v[7]);
  return (1 - f[0]) * near + f[0] * far;
}

}  // namespace

// Node n of manifold m's 3-D table, as a latent point.
Eigen::RowVector3d ParticleFilter::volume_node(int m, Eigen::Index n) const {
  const Terms& t = terms_[m];
  const Eigen::Index g = t.volume_nodes;
  return {t.lo0 + static_cast<double>(n / (g * g)) * t.step0, t.lo1 + static_cast<double>((n / g) % g) * t.step1,
          t.lo2 + static_cast<double>(n % g) * t.step2};
}

// Squared Mahalanobis distances to y0 of f_x->y at the rows of `fy`.
Eigen::VectorXd ParticleFilter::distance_to_standing(int m, const Eigen::MatrixXd& fy) const {
  Eigen::VectorXd d(fy.rows());
  for (Eigen::Index r = 0; r < fy.rows(); ++r)
    d[r] = ((fy.row(r).transpose() - model_->standing_pose).array().square() * terms_[m].switch_inv_var).sum();
  return d;
}

// acc_b_[off, off+cnt) = bilinear interpolation of the tabulated Mahalanobis distance.
void ParticleFilter::switching_from_table(int m, Eigen::Index off, Eigen::Index cnt) {
  const Terms& t = terms_[m];
  for (Eigen::Index r = off; r < off + cnt; ++r)
    acc_b_[r] = interpolate_table(t.switch_table, t.lo0, t.lo1, t.step0, t.step1, x_(r, 0), x_(r, 1));
}

// acc_b_[off, off+cnt) = trilinear interpolation of the 3-D table, first evaluating (in one
// batch) the nodes of the particles' cells that no particle visited before.
void ParticleFilter::switching_from_volume(int m, Eigen::Index off, Eigen::Index cnt) {
  Terms& t = terms_[m];
  const Eigen::Index g = t.volume_nodes;
  const double lo[3] = {t.lo0, t.lo1, t.lo2}, step[3] = {t.step0, t.step1, t.step2};
  double* volume = t.switch_volume.data();
  cells_.resize(static_cast<std::size_t>(cnt));
  pending_.clear();
  for (Eigen::Index r = 0; r < cnt; ++r) {
    const double x[3] = {x_(off + r, 0), x_(off + r, 1), x_(off + r, 2)};
    const VolumeCell c = locate_volume(g, lo, step, x);
    cells_[static_cast<std::size_t>(r)] = {c.base, {c.f[0], c.f[1], c.f[2]}};
    for (int q = 0; q < 8; ++q) {
      const Eigen::Index n = c.base + corner_offset(g, q);
      if (std::isnan(volume[n])) {
        volume[n] = -1;  // queued (a distance is >= 0)
        pending_.push_back(n);
      }
    }
  }
  if (!pending_.empty()) {
    const auto count = static_cast<Eigen::Index>(pending_.size());
    Eigen::MatrixXd nodes(count, 3), fy(count, dy_);
    for (Eigen::Index p = 0; p < count; ++p) nodes.row(p) = volume_node(m, pending_[static_cast<std::size_t>(p)]);
    model_->manifolds[m].pose_regressor->predict(nodes, fy);
    const Eigen::VectorXd d = distance_to_standing(m, fy);
    for (Eigen::Index p = 0; p < count; ++p) volume[pending_[static_cast<std::size_t>(p)]] = d[p];
  }
  for (Eigen::Index r = 0; r < cnt; ++r) {
    const Cell3& c = cells_[static_cast<std::size_t>(r)];
    double v[8];
    for (int q = 0; q < 8; ++q) v[q] = volume[c.base + corner_offset(g, q)];
    acc_b_[off + r] = blend_volume(v, c.f);
  }
}

double ParticleFilter::switching_distance(int m, const Eigen::Ref<const Eigen::RowVectorXd>& x) const {
  if (m < 0 || m >= m_) throw Error("ParticleFilter::switching_distance: no manifold " + std::to_string(m));
  const ActivityModel& a = model_->manifolds[m];
  if (x.size() != a.latent_dim)
    throw Error("ParticleFilter::switching_distance: manifold '" + a.name + "' has d_x = " +
                std::to_string(a.latent_dim) + ", the point has " + std::to_string(x.size()) + " values");
  const Terms& t = terms_[m];
  if (t.switch_table.size() > 0) return interpolate_table(t.switch_table, t.lo0, t.lo1, t.step0, t.step1, x[0], x[1]);
  if (!t.switch_volume.empty()) {  // the corners not evaluated yet are evaluated, not kept
    const Eigen::Index g = t.volume_nodes;
    const double lo[3] = {t.lo0, t.lo1, t.lo2}, step[3] = {t.step0, t.step1, t.step2}, p[3] = {x[0], x[1], x[2]};
    const VolumeCell c = locate_volume(g, lo, step, p);
    Eigen::MatrixXd nodes(8, 3), fy(8, dy_);
    for (int q = 0; q < 8; ++q) nodes.row(q) = volume_node(m, c.base + corner_offset(g, q));
    a.pose_regressor->predict(nodes, fy);
    const Eigen::VectorXd d = distance_to_standing(m, fy);
    double v[8];
    for (int q = 0; q < 8; ++q) {
      const double stored = t.switch_volume[static_cast<std::size_t>(c.base + corner_offset(g, q))];
      v[q] = stored >= 0 ? stored : d[q];
    }
    return blend_volume(v, c.f);
  }
  Eigen::MatrixXd fy(1, dy_);
  a.pose_regressor->predict(x, fy);
  return distance_to_standing(m, fy)[0];
}

void ParticleFilter::reset(std::uint64_t seed) {
  rng_.seed(seed);
  started_ = false;
  have_previous_ = false;
  diag_ = {};
  history_.reset();
  if (use_evidence_history_) evidence_history_.reset();
  last_seen_.setZero(ds_);
  missing_for_.setConstant(ds_, std::numeric_limits<int>::max() / 2);
  calibration_.reset();
  evidence_calibration_.reset();
  if (use_hmm_) hmm_.reset();
}

Eigen::VectorXd ParticleFilter::sensor_offsets() const { return calibration_.offsets(); }

void ParticleFilter::set_lookahead(const Eigen::Ref<const Eigen::MatrixXd>& sequence) {
  if (sequence.cols() != ds_)
    throw Error("ParticleFilter::set_lookahead: the sequence has " + std::to_string(sequence.cols()) +
                " columns, the model reads " + std::to_string(ds_));
  lookahead_ = sequence;
}

// The readout's feature of this frame; a history with future frames reads them from the recorded
// sequence, with the current self-calibration offsets removed.
void ParticleFilter::build_feature() {
  if (!needs_lookahead()) {
    history_.push(completed_, feature_);
  } else {
    push_lookahead_feature();
  }
  // The evidence history (causal only) after the readout's, which may refuse the frame: the two
  // stay in step.
  if (use_evidence_history_) {
    if (own_evidence_calibration_) {
      // completed_ = s - b; the evidence reads s - b_e = completed_ + b - b_e.
      calibration_.offsets(offsets_);
      evidence_calibration_.offsets(evidence_offsets_);
      evidence_input_ = completed_ + offsets_ - evidence_offsets_;
      evidence_history_.push(evidence_input_, evidence_feature_);
    } else {
      evidence_history_.push(completed_, evidence_feature_);
    }
  }
}

void ParticleFilter::push_lookahead_feature() {
  if (history_.frames() >= lookahead_.rows())
    throw Error("the model's readout history (" + model_->readout_history.to_string() + ") reads future frames, but "
                "frame " + std::to_string(history_.frames()) + " is not in the sequence given to set_lookahead (" +
                std::to_string(lookahead_.rows()) + " frames): such a model tracks recorded sequences only "
                "([tracker] mode = offline)");
  const bool calibrate = options_.self_calibration != TrackerOptions::SelfCalibration::None;
  history_.push(completed_, lookahead_, calibrate ? &calibration_ : nullptr, feature_);
}

// self_calibration (TrackerOptions): after the frame's estimate, each observed column's residual to
// the reference (the readout's sensor columns, or the filter's predictive mean) enters the
// forgetting mean. A frame that
// lost every particle (re-initialised) says nothing about the sensors and is left out.
void ParticleFilter::update_offsets(const Eigen::Ref<const Eigen::VectorXd>& s) {
  if (diag_.reinitialised) return;
  if (reference_from_readout_) {
    // The frame's pooled kernel sums (none on a frame whose feature had a missing value the
    // imputation could not fill): with uniform activity weights, their sensor columns are the
    // kernel regression of the calibrated training readings, Σ_α K_α mean_α / Σ_α K_α.
    if (!reference_ready_ || !mix_by_mass(frame_.log_mass, frame_.means.rightCols(ds_), sensor_reference_)) return;
  } else if (reference_from_evidence_) {
    if (!evidence_sensor_reference(sensor_reference_)) return;
  } else {
    for (Eigen::Index j = 0; j < ds_; ++j) sensor_reference_[j] = pred_s_.col(j).dot(weights_);
  }
  calibration_.update(s, sensor_reference_);
}

// Σ_α K_α mean_α / Σ_α K_α over the activities with kernel mass (log_mass finite): with uniform
// activity weights, the kernel regression of the rows' outputs. False when no activity has mass.
bool ParticleFilter::mix_by_mass(const Eigen::Ref<const Eigen::VectorXd>& log_mass,
                                 const Eigen::Ref<const Eigen::MatrixXd>& means, Eigen::Ref<Eigen::VectorXd> out) {
  double top = kNegInf;
  for (Eigen::Index m = 0; m < log_mass.size(); ++m)
    if (std::isfinite(log_mass[m])) top = std::max(top, log_mass[m]);
  if (!std::isfinite(top)) return false;
  out.setZero();
  double total = 0;
  for (Eigen::Index m = 0; m < log_mass.size(); ++m) {
    if (!std::isfinite(log_mass[m])) continue;
    const double w = std::exp(log_mass[m] - top);
    out += w * means.row(m).transpose();
    total += w;
  }
  out /= total;
  return true;
}

bool ParticleFilter::evidence_sensor_reference(Eigen::Ref<Eigen::VectorXd> reference) const {
  // As the readout's reference, from the evidence density's kernel sums on its own feature.
  // (evidence_log_mass_ is 1 x M: its data are the M masses, mapped without a copy.)
  if (!evidence_ready_) return false;
  if (model_->evidence_product)  // the readout product's outputs are [y, s_t]: the sensor columns
    return mix_by_mass(frame_.product_log_mass, frame_.product_means.rightCols(ds_), reference);
  return mix_by_mass(Eigen::Map<const Eigen::VectorXd>(evidence_log_mass_.data(), m_), evidence_means_, reference);
}

// ---------------------------------------------------------------------------------------------
// Particle set

void ParticleFilter::initialise() {
  // Evenly across manifolds (the remainder to the first ones), each block drawn from its prior.
  Eigen::Index row = 0;
  for (int m = 0; m < m_; ++m) {
    const Eigen::Index count = n_ / m_ + (m < n_ % m_ ? 1 : 0);
    offset_[m] = row;
    const Eigen::Index d = model_->manifolds[m].latent_dim;
    model_->manifolds[m].prior->sample(rng_, x_.block(row, 0, count, d));
    std::fill(manifold_.begin() + row, manifold_.begin() + row + count, m);
    row += count;
  }
  offset_[m_] = row;
  logw_.setZero();
  weights_.setConstant(1.0 / static_cast<double>(n_));
}

void ParticleFilter::propagate() {
  if (use_bank_) {
    propagate_bank();
    return;
  }
  // 1. Systematic resampling: one uniform offset, n evenly spaced pointers into the CDF.
  std::uniform_real_distribution<double> unif(0.0, 1.0);
  const double step = 1.0 / static_cast<double>(n_);
  double u = unif(rng_) * step;
  double cdf = weights_[0];
  Eigen::Index j = 0;
  for (Eigen::Index i = 0; i < n_; ++i) {
    while (u > cdf && j < n_ - 1) cdf += weights_[++j];
    ancestor_[i] = j;
    u += step;
  }

  // 2. Activity dynamics: switch with the ancestor's p_switch to a uniformly chosen other one.
  std::fill(count_switch_.begin(), count_switch_.end(), 0);
  std::fill(count_stay_.begin(), count_stay_.end(), 0);
  int switched = 0;
  for (Eigen::Index i = 0; i < n_; ++i) {
    const int from = manifold_[ancestor_[i]];
    int to = from;
    const bool sw = m_ > 1 && unif(rng_) < switch_prob_[ancestor_[i]];
    if (sw) {
      std::uniform_int_distribution<int> other(0, m_ - 2);
      to = other(rng_);
      if (to >= from) ++to;
      ++count_switch_[to];
      ++switched;
    } else {
      ++count_stay_[to];
    }
    switched_[i] = sw;
    target_[i] = to;
  }
  diag_.switched = switched;

  // 3. New blocks: per manifold, switched particles first, then the ones that stay.
  Eigen::Index row = 0;
  for (int m = 0; m < m_; ++m) {
    offset_[m] = row;
    cursor_switch_[m] = row;
    cursor_stay_[m] = row + count_switch_[m];
    row += count_switch_[m] + count_stay_[m];
  }
  offset_[m_] = row;
  for (Eigen::Index i = 0; i < n_; ++i) {
    const int to = target_[i];
    if (switched_[i]) {
      manifold_next_[cursor_switch_[to]++] = to;
    } else {
      const Eigen::Index r = cursor_stay_[to]++;
      x_next_.row(r) = x_.row(ancestor_[i]);
      manifold_next_[r] = to;
    }
  }
  x_.swap(x_next_);
  manifold_.swap(manifold_next_);

  // 4. Pose dynamics (eq. 3): switched particles from the new activity's prior, the others by
  //    that activity's dynamics. One batch call per manifold and component.
  for (int m = 0; m < m_; ++m) {
    const ActivityModel& a = model_->manifolds[m];
    const Eigen::Index d = a.latent_dim;
    if (count_switch_[m] > 0) a.prior->sample(rng_, x_.block(offset_[m], 0, count_switch_[m], d));
    if (count_stay_[m] > 0) {
      a.dynamics->propagate(rng_, x_.block(offset_[m] + count_switch_[m], 0, count_stay_[m], d));
    }
  }
}

void ParticleFilter::weight(const Eigen::Ref<const Eigen::VectorXd>& s, bool use_smoothness) {
  // Missing sensor values (NaN) are left out of the sensor term: mask 0 and value 0, so their
  // squared residual is multiplied by 0 and their normaliser is not added.
  for (Eigen::Index j = 0; j < ds_; ++j) {
    const bool seen = std::isfinite(s[j]);
    obs_[j] = seen ? s[j] : 0.0;
    obs_mask_[j] = seen ? 1.0 : 0.0;
  }
  const bool smooth = use_smoothness && options_.smoothness_weight != 0.0;
  const bool literal_switch = options_.switch_prior == TrackerOptions::SwitchPrior::Literal;
  const Eigen::VectorXd& y0 = model_->standing_pose;

  for (int m = 0; m < m_; ++m) {
    const Eigen::Index off = offset_[m];
    const Eigen::Index cnt = offset_[m + 1] - off;
    if (cnt == 0) continue;
    const ActivityModel& a = model_->manifolds[m];
    const Terms& t = terms_[m];
    const auto xa = x_.block(off, 0, cnt, a.latent_dim);
    a.sensor_regressor->predict(xa, pred_s_.middleRows(off, cnt));
    // f_{x→y} of every particle is needed by the smoothness term and by the exact switching
    // prior; with the smoothness term off and the switching distance tabulated it is skipped.
    const bool tabulated = t.tabulated();
    if (smooth || !tabulated) a.pose_regressor->predict(xa, pred_y_.middleRows(off, cnt));

    // Sensor term: -½ Σ_j mask_j [(f_j - s_j)² / σ_j² + log 2πσ_j²], column by column (the
    // particle block is contiguous down each column, so each line is one vectorised loop).
    auto sens = acc_a_.segment(off, cnt).array();
    sens.setConstant(-0.5 * (obs_mask_ * t.sensor_log_var).sum());
    for (Eigen::Index j = 0; j < ds_; ++j) {
      if (obs_mask_[j] == 0.0) continue;
      sens -= (0.5 * t.sensor_inv_var[j]) * (pred_s_.col(j).segment(off, cnt).array() - obs_[j]).square();
    }
    auto lw = logw_.segment(off, cnt).array();
    lw = options_.sensor_weight * sens;
    if (use_bank_) log_sensor_.segment(off, cnt) = sens.matrix();  // the bank's predictive likelihood

    // Smoothness term against the previous estimate, and the switching prior's Mahalanobis
    // distance to y0, sharing one pass over the predicted poses.
    auto smo = acc_a_.segment(off, cnt).array();
    auto sw = acc_b_.segment(off, cnt).array();
    if (smooth) smo.setZero();
    if (tabulated) {
      if (t.switch_volume.empty()) switching_from_table(m, off, cnt);
      else switching_from_volume(m, off, cnt);
    } else {
      sw.setZero();
    }
    if (smooth || !tabulated) {
      for (Eigen::Index j = 0; j < dy_; ++j) {
        const auto fy = pred_y_.col(j).segment(off, cnt).array();
        if (smooth) smo += t.smooth_inv_var[j] * (fy - previous_pose_[j]).square();
        if (!tabulated) sw += t.switch_inv_var[j] * (fy - y0[j]).square();
      }
    }
    if (smooth) lw += options_.smoothness_weight * (t.smooth_log_norm - 0.5 * smo);

    if (options_.prior_weight != 0.0) {
      a.prior->log_density(xa, log_prior_.segment(off, cnt));
      lw += options_.prior_weight * log_prior_.segment(off, cnt).array();
    }

    // p_switch(x_t), used when these particles are propagated next frame.
    auto ps = switch_prob_.segment(off, cnt).array();
    const double log_norm = literal_switch ? t.switch_log_norm : 0.0;
    ps = ((log_norm - 0.5 * sw).min(0.0).exp() + options_.switch_floor).min(1.0);
  }
  // A plugin returning NaN (or -inf from every term) must not poison the normalisation.
  logw_ = logw_.array().isNaN().select(kNegInf, logw_.array()).matrix();
}

double ParticleFilter::max_log_weight() const { return logw_.maxCoeff(); }

void ParticleFilter::read_out_pose(int best, Eigen::Ref<Eigen::MatrixXd> yq) {
  auto readout = [&](int m, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::MatrixXd> y) {
    const ActivityModel& am = model_->manifolds[m];
    const Eigen::Index dm = am.readout_latent_dim(ds_);
    auto in = readout_in_.leftCols(dm + ds_);
    in.leftCols(dm) = x.head(dm).transpose();
    in.rightCols(ds_) = obs_.matrix().transpose();
    am.pose_readout->predict(in, y);
  };
  if (options_.pose_estimate == PoseEstimate::Readout) {
    readout(best, latent_est_, yq);
    return;
  }
  // Share of the (normalised) weight on each activity.
  for (int m = 0; m < m_; ++m) mass_[m] = weights_.segment(offset_[m], offset_[m + 1] - offset_[m]).sum();
  if (options_.pose_estimate == PoseEstimate::ReadoutBayes) {
    // Posterior mean with the pooled density, in one kernel sum over every activity's frames:
    // activity α's frames weigh w_α, its particle mass blended with a uniform share (b = 1 is
    // the pooled sensor -> pose regression). The floor keeps every weight > 0 (an activity
    // without particles, b = 0) as predict_grouped requires; it matters only where no other
    // activity has training frames near s.
    const double b = options_.readout_prior_blend;
    readout_obs_ = feature_.transpose();
    if (reference_from_readout_) {
      // The per-activity sums serve the pose (weights as below) and the sensor reference.
      model_->pooled_readout->predict_group_sums(readout_obs_, group_log_mass_, frame_.means);
      frame_.log_mass = group_log_mass_.row(0).transpose();
      combine_groups(mass_, frame_, combined_pose_);
      yq = combined_pose_.transpose();
      reference_ready_ = true;
      return;
    }
    group_weight_ = (1 - b) * mass_.array() + b / m_;
    group_weight_ = group_weight_.cwiseMax(1e-12 * group_weight_.maxCoeff());
    if (model_->pooled_sensor_outputs) {
      model_->pooled_readout->predict_grouped(readout_obs_, group_weight_, pooled_out_);
      yq = pooled_out_.leftCols(dy_);
    } else {
      model_->pooled_readout->predict_grouped(readout_obs_, group_weight_, yq);
    }
    return;
  }
  // readout_mixture: Σ_α mass_α readout_α / Σ mass_α over the activities that hold at least
  // readout_min_mass of the total, and always the chosen activity (whose readout is taken at
  // the reported x̂; the others at the weighted mean of their particles).
  const double floor = options_.readout_min_mass * mass_.sum();
  yq.setZero();
  double kept = 0;
  for (int m = 0; m < m_; ++m) {
    if (m != best && (mass_[m] < floor || !(mass_[m] > 0))) continue;  // readout_min_mass 0: no 0/0
    if (m != best) {
      const Eigen::Index off = offset_[m], cnt = offset_[m + 1] - offset_[m];
      const Eigen::Index dm = model_->manifolds[m].latent_dim;
      mixture_x_.head(dm) = (x_.middleRows(off, cnt).leftCols(dm).transpose() * weights_.segment(off, cnt)) / mass_[m];
      readout(m, mixture_x_, mixture_y_);
    } else {
      readout(m, latent_est_, mixture_y_);
    }
    yq += mass_[m] * mixture_y_;
    kept += mass_[m];
  }
  if (kept > 0) yq /= kept;
  else readout(best, latent_est_, yq);  // the chosen activity holds no weight (underflow)
}

void ParticleFilter::estimate(FrameEstimate& out) {
  const double top = max_log_weight();
  weights_ = (logw_.array() - top).exp().matrix();
  const double total = weights_.sum();
  weights_ /= total;
  diag_.max_log_weight = top;
  diag_.effective_sample_size = 1.0 / weights_.squaredNorm();
  impute_missing();
  if (options_.pose_estimate == PoseEstimate::ReadoutBayes) build_feature();

  if (use_hmm_) {  // the HMM decides: the top-k vote below would be unused work
    decide_by_hmm(out);  // sets latent_est_, out.latent and the pose inputs
    finish_pose(out.activity, out);
    return;
  }
  // Top-k particles by weight; ties broken by row so the result does not depend on the
  // standard library's nth_element.
  const Eigen::Index k =
      std::max<Eigen::Index>(1, std::min<Eigen::Index>(n_, std::llround(options_.top_fraction * n_)));
  for (Eigen::Index i = 0; i < n_; ++i) order_[i] = i;
  auto heavier = [this](Eigen::Index a, Eigen::Index b) {
    return logw_[a] > logw_[b] || (logw_[a] == logw_[b] && a < b);
  };
  std::nth_element(order_.begin(), order_.begin() + (k - 1), order_.end(), heavier);

  std::fill(votes_.begin(), votes_.end(), 0);
  std::fill(vote_weight_.begin(), vote_weight_.end(), 0.0);
  for (Eigen::Index r = 0; r < k; ++r) {
    const Eigen::Index i = order_[r];
    ++votes_[manifold_[i]];
    vote_weight_[manifold_[i]] += weights_[i];
  }
  int best = 0;
  for (int m = 1; m < m_; ++m) {
    if (votes_[m] > votes_[best] || (votes_[m] == votes_[best] && vote_weight_[m] > vote_weight_[best])) best = m;
  }
  const ActivityModel& a = model_->manifolds[best];
  const Eigen::Index d = a.latent_dim;
  latent_est_.head(d).setZero();
  double wsum = 0;
  for (Eigen::Index r = 0; r < k; ++r) {
    const Eigen::Index i = order_[r];
    if (manifold_[i] != best) continue;
    latent_est_.head(d) += weights_[i] * x_.row(i).head(d).transpose();
    wsum += weights_[i];
  }
  if (wsum > 0) {
    latent_est_.head(d) /= wsum;
  } else {  // every deciding particle had weight 0 (underflow): plain mean
    for (Eigen::Index r = 0; r < k; ++r) {
      if (manifold_[order_[r]] == best) latent_est_.head(d) += x_.row(order_[r]).head(d).transpose();
    }
    latent_est_.head(d) /= votes_[best];
  }

  out.activity = best;
  out.confidence = static_cast<double>(votes_[best]) / static_cast<double>(k);
  if (out.latent.size() != d) out.latent.resize(d);
  out.latent = latent_est_.head(d);
  finish_pose(best, out);
}

// A sensor value that is missing (a dropout) is replaced, for the readouts only, by what the
// filter expects it to be: the posterior predictive mean of that column over every particle,
// Σ_p w_p f_{x→s}(x_p), where the weights already hold the values that were observed (and the
// dynamics, so a value missing for a whole sequence follows the tracked motion); with
// missing_hold_frames > 0 a short gap keeps the last observed value instead. The readouts are
// kernel regressions on the complete observation; without this, a frame with one missing cell
// had to fall back to f_{x→y}(x̂) (docs/results.md section 10). The sensor likelihood itself
// never sees an imputed value (obs_mask_ keeps the truth).
void ParticleFilter::impute_missing() {
  frame_missing_ = obs_mask_.minCoeff() == 0.0;
  for (Eigen::Index j = 0; j < ds_; ++j) {
    completed_[j] = obs_mask_[j] > 0 ? obs_[j] : std::nan("");
    if (obs_mask_[j] > 0) {
      last_seen_[j] = obs_[j];
      missing_for_[j] = 0;
    } else {
      ++missing_for_[j];
    }
  }
  if (!frame_missing_ || options_.pose_estimate == PoseEstimate::Latent ||
      options_.missing_values != TrackerOptions::MissingValues::Impute)
    return;
  for (Eigen::Index j = 0; j < ds_; ++j) {
    if (obs_mask_[j] > 0) continue;
    completed_[j] = missing_for_[j] <= options_.missing_hold_frames ? last_seen_[j] : pred_s_.col(j).dot(weights_);
    obs_[j] = completed_[j];
  }
}

void ParticleFilter::finish_pose(int best, FrameEstimate& out) {
  const ActivityModel& a = model_->manifolds[best];
  const Eigen::Index d = a.latent_dim;
  if (out.pose.size() != dy_) out.pose.resize(dy_);
  Eigen::Map<Eigen::MatrixXd> yq(out.pose.data(), 1, dy_);
  // The readout needs the whole observation; a frame with a missing sensor value falls back to
  // f_{x→y}(x̂) (obs_mask_ is all 1 for a complete frame).
  if (use_hmm_ && frame_.complete && have_group_sums_) {
    combine_groups(hmm_.belief(), frame_, out.pose);
  } else if (use_bank_ && frame_.complete) {
    bank_pose(yq);
  } else if (options_.pose_estimate != PoseEstimate::Latent && completed_.allFinite() && !use_hmm_) {
    read_out_pose(best, yq);
  } else {
    Eigen::Map<const Eigen::MatrixXd> xq(latent_est_.data(), 1, d);
    a.pose_regressor->predict(xq, yq);
  }
  raw_pose_ = out.pose;
  if (use_hmm_) frame_.raw_pose = out.pose;
  // Causal smoothing of the output (pose vectors are small rotation vectors about per-joint
  // references, so a convex blend is a valid pose); restarts after a re-initialisation.
  if (options_.pose_smoothing > 0 && have_previous_ && !diag_.reinitialised) {
    out.pose = options_.pose_smoothing * previous_pose_ + (1 - options_.pose_smoothing) * out.pose;
  }
  previous_pose_ = out.pose;
  have_previous_ = true;
}

void ParticleFilter::step(const Eigen::Ref<const Eigen::VectorXd>& s, FrameEstimate& out) {
  if (s.size() != ds_) {
    throw Error("ParticleFilter::step: the observation has " + std::to_string(s.size()) +
                " values, the model was trained on " + std::to_string(ds_) + " sensor columns");
  }
  diag_.switched = 0;
  diag_.reinitialised = false;
  reference_ready_ = false;
  evidence_ready_ = false;
  product_ready_ = false;
  frame_.product = false;  // set by pooled_group_sums when the pose reads the product this frame
  if (!started_) {
    initialise();
    started_ = true;
  } else {
    propagate();
  }
  const bool calibrate = options_.self_calibration != TrackerOptions::SelfCalibration::None;
  if (calibrate) calibration_.apply(s, calibrated_obs_);  // NaN (missing) stays NaN
  const Eigen::Ref<const Eigen::VectorXd> obs = calibrate ? Eigen::Ref<const Eigen::VectorXd>(calibrated_obs_) : s;
  weight(obs, have_previous_);
  if (!std::isfinite(max_log_weight())) {
    // Every particle lost its weight: start again from the priors without the smoothness
    // term (its reference, the previous estimate, is what was lost). If even that leaves
    // nothing, fall back to uniform weights so the frame still gets an estimate.
    initialise();
    weight(obs, false);
    if (!std::isfinite(max_log_weight())) logw_.setZero();
    diag_.reinitialised = true;
  }
  out.reinitialised = diag_.reinitialised;
  estimate(out);
  if (calibrate) update_offsets(s);
  if (own_evidence_calibration_ && !diag_.reinitialised && evidence_sensor_reference(evidence_reference_))
    evidence_calibration_.update(s, evidence_reference_);
}

// activity_model = hmm: the activity from the HMM over activities (evidence: the per-activity kernel
// mass of the evidence density, or else of the pooled readout, optionally the particle mass), the latent
// x̂ = the weighted mean of that activity's particles.
void ParticleFilter::decide_by_hmm(FrameEstimate& out) {
  for (int m = 0; m < m_; ++m) mass_[m] = weights_.segment(offset_[m], offset_[m + 1] - offset_[m]).sum();
  // The pooled readout's feature (empty with pose_estimate = latent, which only the bank allows).
  frame_.complete = options_.pose_estimate == PoseEstimate::ReadoutBayes && feature_.allFinite();
  have_group_sums_ = frame_.complete && need_group_sums_;
  if (use_bank_) {
    // log e_α = bank_evidence_weight · log p(s_t | s_1..t-1, α) [+ the density] [+ the mass].
    bank_evidence();
    if (have_group_sums_) {
      pooled_group_sums();
      frame_.log_mass = group_log_mass_.row(0).transpose();
      reference_ready_ = true;
    } else {
      frame_.log_mass.setConstant(kNegInf);
    }
    frame_.evidence = options_.bank_evidence_weight * bank_loglik_;
    if (have_group_sums_) add_density_evidence();
  } else if (frame_.complete) {
    pooled_group_sums();
    frame_.log_mass = group_log_mass_.row(0).transpose();
    reference_ready_ = true;
    frame_.evidence.setZero();  // the density term (add_density_evidence), then the mass
    if (!add_density_evidence() && !(options_.hmm_filter_weight > 0)) frame_.evidence.setConstant(kNegInf);
  } else {
    // A missing value: the pooled readout cannot be asked; only the filter speaks (if it may).
    frame_.log_mass.setConstant(kNegInf);
    frame_.evidence.setConstant(options_.hmm_filter_weight > 0 ? 0.0 : kNegInf);
  }
  if (options_.hmm_filter_weight > 0)
    frame_.evidence.array() += options_.hmm_filter_weight * (mass_.array() + 1e-3).log();
  double top = kNegInf;
  for (int m = 0; m < m_; ++m)
    if (std::isfinite(frame_.evidence[m])) top = std::max(top, frame_.evidence[m]);
  if (std::isfinite(top)) {
    // The floor: no activity is excluded for good by one frame (a truncated kernel gives -inf).
    for (int m = 0; m < m_; ++m)
      if (!(frame_.evidence[m] >= top - kEvidenceFloor)) frame_.evidence[m] = top - kEvidenceFloor;
  }
  const Eigen::VectorXd& belief = hmm_.forward(frame_.evidence);
  Eigen::Index best = 0;
  out.confidence = belief.maxCoeff(&best);
  out.activity = static_cast<int>(best);
  // Each manifold's weighted mean latent (the offline pass may choose another activity).
  for (int m = 0; m < m_; ++m) {
    const Eigen::Index off = offset_[m], cnt = offset_[m + 1] - offset_[m];
    const Eigen::Index dm = model_->manifolds[m].latent_dim;
    auto row = frame_.latents.row(m).head(dm);
    if (cnt > 0 && mass_[m] > 0) {
      row = (x_.middleRows(off, cnt).leftCols(dm).transpose() * weights_.segment(off, cnt)).transpose() / mass_[m];
    } else if (cnt > 0) {
      row = x_.middleRows(off, cnt).leftCols(dm).colwise().mean();
    } else {  // no particle on this manifold: the centre of its training embedding
      row = latent_centres_.row(m).head(dm);
    }
  }
  const Eigen::Index d = model_->manifolds[best].latent_dim;
  latent_est_.head(d) = frame_.latents.row(best).head(d).transpose();
  if (out.latent.size() != d) out.latent.resize(d);
  out.latent = latent_est_.head(d);
}

void ParticleFilter::pooled_group_sums() {
  readout_obs_ = feature_.transpose();
  if (!reweighted_ || !evidence_feature_.allFinite()) {
    model_->pooled_readout->predict_group_sums(readout_obs_, group_log_mass_, frame_.means);
    return;
  }
  // The readout product's sums in the same search: each found row's log kernel on the evidence
  // feature's part after the readout's (the lambda is made here, not kept: a copied tracker must
  // not read another's feature).
  const auto weights = [this](const std::vector<Eigen::Index>& rows, const std::vector<double>& /*u2*/,
                              std::vector<double>& log_weight) {
    const Eigen::Index e = evidence_feature_.size() - product_lead_;
    const double* q = evidence_feature_.data() + product_lead_;
    const double* f = model_->readout_product_features.data();
    log_weight.resize(rows.size());
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const double* r = f + rows[k] * e;
      double d2 = 0;
      for (Eigen::Index c = 0; c < e; ++c) d2 += (q[c] - r[c]) * (q[c] - r[c]);
      log_weight[k] = std::isnan(d2) ? kNegInf : product_scale_ * d2;  // NaN: a row without the feature
    }
  };
  // The columns each set is read for: the readout's pose unless the product gives it, its sensor
  // columns (the readout reference); the product's pose for the pose, its sensor columns for
  // self_calibration = evidence with the product as the activity's density.
  const bool evidence_reference = reference_from_evidence_ && model_->evidence_product;
  const ReweightedGroupSums::Columns columns{pose_from_product_ ? dy_ : 0, -1};
  const ReweightedGroupSums::Columns columns2{pose_from_product_ ? 0 : dy_, evidence_reference ? -1 : dy_};
  Eigen::Map<Eigen::MatrixXd> product_log_mass(frame_.product_log_mass.data(), 1, m_);
  reweighted_->predict_group_sums_reweighted(readout_obs_, weights, group_log_mass_, frame_.means, product_log_mass,
                                             frame_.product_means, columns, columns2);
  // Usable where some activity has mass: a frame whose found rows all lack the feature has none.
  product_ready_ = frame_.product_log_mass.array().isFinite().any();
  frame_.product = pose_from_product_ && product_ready_;
  if (pose_from_product_ && !product_ready_)  // the readout's pose, which was not accumulated
    model_->pooled_readout->predict_group_sums(readout_obs_, group_log_mass_, frame_.means);
}

bool ParticleFilter::add_density_evidence() {
  // Weight 0 means no density term at all: 0 * log 0 would be NaN for an activity without
  // kernel support near the feature, and the floor would then exclude that activity, a hidden
  // density gate.
  if (!(options_.hmm_evidence_weight > 0)) return true;
  if (!use_evidence_density_) {
    frame_.evidence.array() += options_.hmm_evidence_weight * (frame_.log_mass - log_group_rows_).array();
    return true;
  }
  if (!evidence_feature_.allFinite()) return false;  // a missing value in the evidence history
  if (model_->evidence_product) {
    // No product with mass (every row found lacks the feature): no density this frame, as for a
    // missing value, rather than -inf for every activity.
    if (!product_ready_) return false;
    evidence_ready_ = true;
    frame_.evidence.array() += options_.hmm_evidence_weight * (frame_.product_log_mass - log_evidence_rows_).array();
    return true;
  }
  evidence_obs_ = evidence_feature_.transpose();
  model_->evidence_density->predict_group_sums(evidence_obs_, evidence_log_mass_, evidence_means_);
  evidence_ready_ = true;
  frame_.evidence.array() +=
      options_.hmm_evidence_weight * (evidence_log_mass_.row(0).transpose() - log_evidence_rows_).array();
  return true;
}

void ParticleFilter::combine_groups(const Eigen::Ref<const Eigen::VectorXd>& posterior, const HmmFrame& frame,
                                    Eigen::Ref<Eigen::VectorXd> pose) const {
  // readout_bayes with the posterior as the activity weight: Σ_α w_α K_α mean_α / Σ_α w_α K_α.
  const double b = options_.readout_prior_blend;
  // pose_kernel = product: the readout product's sums (the frame's log_mass/means stay the
  // readout's, the calibration reference's).
  const Eigen::VectorXd& log_mass = frame.product ? frame.product_log_mass : frame.log_mass;
  const Eigen::MatrixXd& means = frame.product ? frame.product_means : frame.means;
  double top = kNegInf;
  for (int m = 0; m < m_; ++m)
    if (std::isfinite(log_mass[m])) top = std::max(top, log_mass[m]);
  pose.setZero();
  double total = 0;
  for (int m = 0; m < m_; ++m) {
    if (!std::isfinite(log_mass[m])) continue;
    const double w = ((1 - b) * posterior[m] + b / m_) * std::exp(log_mass[m] - top);
    if (!(w > 0)) continue;
    pose += w * means.row(m).head(dy_).transpose();
    total += w;
  }
  if (total > 0) {
    pose /= total;
  } else {  // cannot happen with a fitted pooled readout (the nearest group has mass); be safe
    for (int m = 0; m < m_; ++m)
      if (std::isfinite(log_mass[m])) {
        pose = means.row(m).head(dy_).transpose();
        return;
      }
  }
}

}  // namespace manitrack::engine
