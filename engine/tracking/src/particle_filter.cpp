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
// Options

const OptionTable<TrackerOptions>& TrackerOptions::table() {
  using O = TrackerOptions;
  static const OptionTable<O> t =
      OptionTable<O>("[tracker]")
          .integer("particles", &O::particles, "number of particles over all activities (paper: 400 for 10 activities)",
                   "[1, )")
          .real("sensor_weight", &O::sensor_weight, "exponent of the sensor term N(s; f_x->s(x), Sigma_s) (paper: 1)",
                "[0, )")
          .choice("sensor_covariance", &O::sensor_covariance,
                  {{"data", SensorCovariance::Data}, {"residual", SensorCovariance::Residual}},
                  "Sigma_s: data = covariance of training sensors (paper), residual = of s - f_x->s(x)")
          .real("sensor_covariance_scale", &O::sensor_covariance_scale, "multiplies Sigma_s (paper: 1)", "(0, )")
          .real("sensor_std_floor", &O::sensor_std_floor,
                "lower bound on each sensor standard deviation, observation units (paper: 0 = none)", "[0, )")
          .real("smoothness_weight", &O::smoothness_weight,
                "exponent of the smoothness term N(y_t-1; f_x->y(x), Sigma_y) (paper: 1; 0 = off)", "[0, )")
          .real("smoothness_covariance_scale", &O::smoothness_covariance_scale,
                "multiplies Sigma_y in the smoothness term (paper: 1)", "(0, )")
          .real("prior_weight", &O::prior_weight, "exponent of p_pose(x) in the particle weight (paper: 1)", "[0, )")
          .choice("switch_prior", &O::switch_prior,
                  {{"literal", SwitchPrior::Literal}, {"peak_normalised", SwitchPrior::PeakNormalised}},
                  "switching prior Gaussian: literal density clamped to 1 (paper) or peak_normalised (peak 1)")
          .real("switch_covariance_scale", &O::switch_covariance_scale,
                "multiplies Sigma_y in the switching prior (paper: 1)", "(0, )")
          .real("switch_floor", &O::switch_floor, "p_k, minimum switching probability per particle and frame", "[0, 1]")
          .real("top_fraction", &O::top_fraction, "fraction of highest-weight particles that decide the estimate",
                "(0, 1]")
          .integer("switch_grid", &O::switch_grid,
                   "switching prior per particle: 0 = exact (paper), G = tabulated on a G x G latent grid (2-D "
                   "manifolds, G >= 2)",
                   "[0, 4096]")
          .choice("pose_estimate", &O::pose_estimate,
                  {{"latent", PoseEstimate::Latent},
                   {"readout", PoseEstimate::Readout},
                   {"readout_mixture", PoseEstimate::ReadoutMixture},
                   {"readout_bayes", PoseEstimate::ReadoutBayes}},
                  "pose output: latent = f_x->y(x_hat) (paper); readout = the chosen activity's pose_readout "
                  "f_(x,s)->y(x_hat, s_t); readout_mixture = those of every activity, weighted by its particle mass; "
                  "readout_bayes = weighted by particle mass times the pooled activity density q(s)")
          .real("pose_smoothing", &O::pose_smoothing,
                "output pose = b * previous output + (1 - b) * this frame's pose (causal exponential smoothing; "
                "paper: 0)",
                "[0, 1)")
          .choice("missing_values", &O::missing_values,
                  {{"impute", MissingValues::Impute}, {"fallback", MissingValues::Fallback}},
                  "a frame with missing sensor values: impute = the readouts see each missing value as the "
                  "filter's posterior predictive mean; fallback = the pose is f_x->y(x_hat) (before 0.4). "
                  "pose_estimate = latent ignores it")
          .integer("missing_hold_frames", &O::missing_hold_frames,
                   "missing_values = impute: a value missing for at most this many frames keeps its last observed "
                   "value (0 = always the filter's predictive mean)",
                   "[0, )")
          .real("readout_prior_blend", &O::readout_prior_blend,
                "readout_bayes: activity weights (1 - b) * particle mass + b / activities (b = 1: the pooled "
                "regression)",
                "[0, 1]")
          .real("readout_min_mass", &O::readout_min_mass,
                "readout_mixture: activities holding less of the particle weight are left out (bounds the cost)",
                "[0, 1)")
          .choice("activity_model", &O::activity_model,
                  {{"particles", ActivityModel::Particles}, {"hmm", ActivityModel::Hmm}, {"bank", ActivityModel::Bank}},
                  "the reported activity: particles = the top particles' vote (paper); hmm = an HMM over activities "
                  "whose evidence is each activity's kernel density of the pooled readout's input (needs "
                  "readout_bayes); bank = one particle filter per activity, each filter's predictive likelihood as "
                  "the HMM's evidence (readout_bayes or latent)")
          .real("hmm_stay", &O::hmm_stay, "activity_model = hmm: probability that the activity stays from frame to frame",
                "(0, 1)")
          .real("hmm_evidence_weight", &O::hmm_evidence_weight,
                "activity_model = hmm: exponent of the activity densities in the evidence (< 1 tempers them)", "[0, )")
          .real("hmm_filter_weight", &O::hmm_filter_weight,
                "activity_model = hmm: exponent of the filter's particle mass per activity in the evidence (0 = not "
                "used)",
                "[0, )")
          .real("bank_evidence_weight", &O::bank_evidence_weight,
                "activity_model = bank: exponent of each filter's predictive likelihood p(s_t | s_1..t-1, a) in the "
                "HMM evidence",
                "[0, )")
          .real("bank_refresh", &O::bank_refresh,
                "activity_model = bank: fraction of each filter's particles drawn from its prior every frame", "[0, 1]")
          .choice("bank_mixing", &O::bank_mixing, {{"fixed", BankMixing::Fixed}, {"imm", BankMixing::Imm}},
                  "activity_model = bank: fixed = bank_refresh for every filter; imm = each filter redraws the share "
                  "of its mass that switched into it under the HMM posterior and the switching prior (at least "
                  "bank_refresh)")
          .choice("bank_likelihood", &O::bank_likelihood,
                  {{"sensor", BankLikelihood::Sensor}, {"update", BankLikelihood::Update}},
                  "activity_model = bank: each filter's predictive likelihood of the sensor term alone, or of the "
                  "whole particle weight (the normaliser of its update, with the pose prior)")
          .choice("mode", &O::mode, {{"online", Mode::Online}, {"offline", Mode::Offline}},
                  "online = causal, frame by frame (streams); offline = a recorded sequence at once: activity_model = "
                  "hmm runs forward-backward and the pose smoothing runs both ways (zero lag)");
  return t;
}

std::string TrackerOptions::name(PoseEstimate v) {
  TrackerOptions o;
  o.pose_estimate = v;
  return table().print(o).at("pose_estimate");
}

TrackerOptions TrackerOptions::from(const ParameterValues& v) {
  TrackerOptions o = table().parse(v);
  o.validate();
  return o;
}

ParameterValues TrackerOptions::to_values() const { return table().values(*this, "[tracker]"); }

void TrackerOptions::validate() const {
  table().validate(*this, "[tracker]");  // every declared range
  if (switch_grid == 1) throw Error("[tracker] switch_grid: expected 0 (exact) or a grid size in [2, 4096], found 1");
  if (activity_model == ActivityModel::Hmm && pose_estimate != PoseEstimate::ReadoutBayes)
    throw Error("[tracker] activity_model = hmm: needs pose_estimate = readout_bayes (the HMM's evidence comes from "
                "the pooled readout's per-activity kernel sums), found pose_estimate = " + name(pose_estimate));
  if (activity_model == ActivityModel::Bank && pose_estimate != PoseEstimate::ReadoutBayes &&
      pose_estimate != PoseEstimate::Latent)
    throw Error("[tracker] activity_model = bank: needs pose_estimate = readout_bayes (the pooled readout weighted "
                "by the HMM posterior) or latent, found pose_estimate = " + name(pose_estimate));
}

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
    if (!pooled || pooled->group_count() != m_ || pooled->input_dim() != dz || pooled->output_dim() != dy_) {
      throw Error("[tracker] pose_estimate = readout_bayes, but the model has no pooled readout (grouped by its " +
                  std::to_string(m_) + " manifolds, sensors -> pose); train it with [train] readout_bandwidth = "
                  "pooled and readout_inputs = sensors (and a [pose_readout]); model files written before "
                  "manitrack 0.2 must be retrained");
    }
  }
  if (options_.pose_estimate == PoseEstimate::ReadoutBayes) {
    history_ = data::HistoryBuffer(model_->readout_history, ds_);
    feature_.resize(history_.feature_dim());
  }
  use_bank_ = options_.activity_model == TrackerOptions::ActivityModel::Bank;
  use_hmm_ = options_.activity_model == TrackerOptions::ActivityModel::Hmm || use_bank_;
  // The bank needs the per-activity kernel sums only for the density evidence and for the
  // offline pass (which reads the pose out again with the smoothed posterior); online without
  // the density its pose is one grouped kernel sum (bank_pose).
  need_group_sums_ = !use_bank_ || (options_.pose_estimate == PoseEstimate::ReadoutBayes &&
                                    (options_.hmm_evidence_weight > 0 || options_.mode == TrackerOptions::Mode::Offline));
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
    frame_.means.resize(m_, dy_);
    frame_.latents.resize(m_, std::max<Eigen::Index>(1, model_->max_latent_dim()));
    frame_.raw_pose.resize(dy_);
    group_log_mass_.resize(1, m_);
  }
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
  for (int m = 0; m < m_; ++m) tabulate_switching(m);
  reset(1);
}

void ParticleFilter::tabulate_switching(int m) {
  const ActivityModel& a = model_->manifolds[m];
  Terms& t = terms_[m];
  const int g = options_.switch_grid;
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

// acc_b_[off, off+cnt) = bilinear interpolation of the tabulated Mahalanobis distance.
void ParticleFilter::switching_from_table(int m, Eigen::Index off, Eigen::Index cnt) {
  const Terms& t = terms_[m];
  const Eigen::Index g = t.switch_table.rows();
  for (Eigen::Index r = off; r < off + cnt; ++r) {
    const double u = std::clamp((x_(r, 0) - t.lo0) / t.step0, 0.0, static_cast<double>(g - 1));
    const double v = std::clamp((x_(r, 1) - t.lo1) / t.step1, 0.0, static_cast<double>(g - 1));
    const Eigen::Index i = std::min<Eigen::Index>(static_cast<Eigen::Index>(u), g - 2);
    const Eigen::Index j = std::min<Eigen::Index>(static_cast<Eigen::Index>(v), g - 2);
    const double fu = u - i, fv = v - j;
    acc_b_[r] = (1 - fu) * ((1 - fv) * t.switch_table(i, j) + fv * t.switch_table(i, j + 1)) +
                fu * ((1 - fv) * t.switch_table(i + 1, j) + fv * t.switch_table(i + 1, j + 1));
  }
}

void ParticleFilter::reset(std::uint64_t seed) {
  rng_.seed(seed);
  started_ = false;
  have_previous_ = false;
  diag_ = {};
  history_.reset();
  last_seen_.setZero(ds_);
  missing_for_.setConstant(ds_, std::numeric_limits<int>::max() / 2);
  if (use_hmm_) hmm_.reset();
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
    const bool tabulated = t.switch_table.size() > 0;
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
      switching_from_table(m, off, cnt);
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
    group_weight_ = (1 - b) * mass_.array() + b / m_;
    group_weight_ = group_weight_.cwiseMax(1e-12 * group_weight_.maxCoeff());
    readout_obs_ = feature_.transpose();
    model_->pooled_readout->predict_grouped(readout_obs_, group_weight_, yq);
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
  if (options_.pose_estimate == PoseEstimate::ReadoutBayes) history_.push(completed_, feature_);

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
  if (!started_) {
    initialise();
    started_ = true;
  } else {
    propagate();
  }
  weight(s, have_previous_);
  if (!std::isfinite(max_log_weight())) {
    // Every particle lost its weight: start again from the priors without the smoothness
    // term (its reference, the previous estimate, is what was lost). If even that leaves
    // nothing, fall back to uniform weights so the frame still gets an estimate.
    initialise();
    weight(s, false);
    if (!std::isfinite(max_log_weight())) logw_.setZero();
    diag_.reinitialised = true;
  }
  out.reinitialised = diag_.reinitialised;
  estimate(out);
}

// activity_model = hmm: the activity from the HMM over activities (evidence: the pooled readout's
// kernel mass per activity at the observation feature, optionally the particle mass), the latent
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
      readout_obs_ = feature_.transpose();
      model_->pooled_readout->predict_group_sums(readout_obs_, group_log_mass_, frame_.means);
      frame_.log_mass = group_log_mass_.row(0).transpose();
    } else {
      frame_.log_mass.setConstant(kNegInf);
    }
    frame_.evidence = options_.bank_evidence_weight * bank_loglik_;
    if (have_group_sums_ && options_.hmm_evidence_weight > 0)
      frame_.evidence.array() += options_.hmm_evidence_weight * (frame_.log_mass - log_group_rows_).array();
  } else if (frame_.complete) {
    readout_obs_ = feature_.transpose();
    model_->pooled_readout->predict_group_sums(readout_obs_, group_log_mass_, frame_.means);
    frame_.log_mass = group_log_mass_.row(0).transpose();
    frame_.evidence = options_.hmm_evidence_weight * (frame_.log_mass - log_group_rows_);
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
      row = model_->manifolds[m].latent_train.leftCols(dm).colwise().mean();
    }
  }
  const Eigen::Index d = model_->manifolds[best].latent_dim;
  latent_est_.head(d) = frame_.latents.row(best).head(d).transpose();
  if (out.latent.size() != d) out.latent.resize(d);
  out.latent = latent_est_.head(d);
}

void ParticleFilter::combine_groups(const Eigen::Ref<const Eigen::VectorXd>& posterior, const HmmFrame& frame,
                                    Eigen::Ref<Eigen::VectorXd> pose) const {
  // readout_bayes with the posterior as the activity weight: Σ_α w_α K_α mean_α / Σ_α w_α K_α.
  const double b = options_.readout_prior_blend;
  double top = kNegInf;
  for (int m = 0; m < m_; ++m)
    if (std::isfinite(frame.log_mass[m])) top = std::max(top, frame.log_mass[m]);
  pose.setZero();
  double total = 0;
  for (int m = 0; m < m_; ++m) {
    if (!std::isfinite(frame.log_mass[m])) continue;
    const double w = ((1 - b) * posterior[m] + b / m_) * std::exp(frame.log_mass[m] - top);
    if (!(w > 0)) continue;
    pose += w * frame.means.row(m).transpose();
    total += w;
  }
  if (total > 0) {
    pose /= total;
  } else {  // cannot happen with a fitted pooled readout (the nearest group has mass); be safe
    for (int m = 0; m < m_; ++m)
      if (std::isfinite(frame.log_mass[m])) {
        pose = frame.means.row(m).transpose();
        return;
      }
  }
}

}  // namespace manitrack::engine
