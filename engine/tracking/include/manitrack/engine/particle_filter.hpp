// The switching particle filter of docs/method.md "Tracking", equations (1)-(4).
//
// State per particle: latent pose x (a row of d_x numbers) and activity index α. Each frame
//   1. resample systematically by the previous weights;
//   2. propagate (eq. 2, 3): with probability p^α_switch(x_{t-1}) a particle jumps to a
//      uniformly chosen OTHER activity and draws x_t from that activity's prior p_pose;
//      otherwise x_t comes from the activity's dynamics plugin (the random walk N(x_{t-1}, Σ_x));
//   3. weight (eq. 4), in log space:
//        log w = sensor_weight     · log N(s_t; f_{x→s}(x_t), c_s Σ_s)      (observed entries of s only)
//              + smoothness_weight · log N(y_{t-1}; f_{x→y}(x_t), c_y Σ_y)  (y_{t-1}: previous estimate)
//              + prior_weight      · log p_pose(x_t)
//   4. estimate: the activity most frequent among the top_fraction·n highest-weight particles;
//      the latent x̂ = weight-normalised mean of that activity's particles among them; the pose
//      ŷ = f_{x→y}(x̂) (pose_estimate = latent), or ŷ = f_{(x,s)→y}(x̂, s_t) from the model's
//      optional pose_readout (pose_estimate = readout), which adds what the current observation
//      says about the pose beyond the low-dimensional manifold.
// The switching probability of a particle is p_switch(x) = min(1, g(f_{x→y}(x)) + p_k) with
//   g = N(f_{x→y}(x); y0, c_w Σ_y) as a density             (switch_prior = literal; docs/method.md)
//   g = exp(-½ (f-y0)ᵀ (c_w Σ_y)⁻¹ (f-y0)), the density / its peak  (switch_prior = peak_normalised)
// The literal density in ~60 dimensions peaks near e^100; the min(1, ·) keeps it a probability.
//
// When every weight vanishes (all -inf or NaN) the filter re-initialises from the priors, weights
// again without the smoothness term (whose reference was the lost estimate) and flags the frame.
//
// Hot path: particles are kept grouped by activity in contiguous row blocks, so each frame makes
// one batch call per activity per component; all buffers are allocated in reset(), none per frame
// (beyond what a plugin does internally). Deterministic for a seed.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/data/history.hpp"
#include "manitrack/engine/activity_hmm.hpp"
#include "manitrack/engine/compound_model.hpp"
#include "manitrack/engine/estimator.hpp"
#include "manitrack/sdk/options.hpp"
#include "manitrack/sdk/parameters.hpp"
#include "manitrack/sdk/plugin.hpp"

namespace manitrack::engine {

// The [tracker] section. Defaults are the literal method (share/configs/paper.ini); the
// tuned values of share/configs/default.ini are given as "default.ini:" where they differ.
//
// Each option is declared once: the member and its default here, its name, one-line doc and range
// or choices in TrackerOptions::table() (particle_filter.cpp); parameters(), from(), to_values()
// and validate() all follow from that table. Choices are enums, so the filter compares no string.
struct TrackerOptions {
  enum class SensorCovariance { Data, Residual };
  enum class SwitchPrior { Literal, PeakNormalised };
  enum class PoseEstimate { Latent, Readout, ReadoutMixture, ReadoutBayes };
  enum class ActivityModel { Particles, Hmm, Bank };
  enum class BankMixing { Fixed, Imm };
  enum class BankLikelihood { Sensor, Update };
  enum class Mode { Online, Offline };
  enum class MissingValues { Impute, Fallback };

  // n, the number of particles over all activities (docs/method.md: 400 for 10 activities; scale it
  // linearly with the number of activities). At start they are split evenly across manifolds.
  int particles = 400;
  // Exponent of the sensor term N(s; f_{x→s}(x), Σ_s). Lower it (<1) to temper a sharp
  // likelihood that collapses the particle set.
  double sensor_weight = 1.0;
  // Which Σ_s: "data" = diagonal covariance of the training sensors S^α (docs/method.md "Covariances");
  // "residual" = covariance of S^α - f_{x→s}(X^α), i.e. what the map fails to explain, which
  // is the quantity a likelihood needs. default.ini: residual.
  SensorCovariance sensor_covariance = SensorCovariance::Data;
  // Multiplies Σ_s. Raise it when test sensors are noisier than training sensors.
  double sensor_covariance_scale = 1.0;
  // Lower bound on every sensor standard deviation (observation units, degrees for pitch/roll),
  // applied after the scale: keeps a near-perfect training fit from making the likelihood a
  // needle. 0 = none (paper). default.ini: about the sensor noise.
  double sensor_std_floor = 0.0;
  // Exponent of the smoothness term N(y_{t-1}; f_{x→y}(x), Σ_y). 1 = paper. With ~60 pose
  // dimensions against 12 sensor values it dominates and locks the filter onto its current
  // activity (docs/method.md "Tracking"); 0 switches it off. default.ini: 0.
  double smoothness_weight = 1.0;
  // Multiplies Σ_y in the smoothness term (tempering: >1 flattens it).
  double smoothness_covariance_scale = 1.0;
  // Exponent of p_pose(x) in the weight. 1 = paper; 0 leaves the prior to the initialisation and
  // switching only.
  double prior_weight = 1.0;
  // "literal" = N(f(x); y0, Σ_y) as a density, clamped so p_switch ≤ 1 (docs/method.md "The standing pose y0 and the switching prior");
  // "peak_normalised" = the same Gaussian scaled to peak 1 before adding p_k. default.ini:
  // peak_normalised.
  SwitchPrior switch_prior = SwitchPrior::Literal;
  // Multiplies Σ_y in the switching prior; >1 widens the region around y0 where particles switch.
  double switch_covariance_scale = 1.0;
  // p_k, the constant minimum switching probability per particle and frame. Higher finds a new
  // activity sooner but spends more particles away from the current one.
  double switch_floor = 0.01;
  // Fraction of the n particles, highest weight first, that decide the estimate (at least 1).
  double top_fraction = 0.1;
  // How the switching prior's Mahalanobis distance (f_{x→y}(x) - y0)ᵀ Σ⁻¹ (f_{x→y}(x) - y0) is
  // evaluated per particle. 0 = exactly, from f_{x→y} of every particle every frame (paper).
  // G > 0 = for 2-D manifolds, tabulated once on a G x G grid over the training embedding's
  // bounding box (plus 10 % margin; clamped outside) and interpolated bilinearly, which saves
  // the d_y-output pose regression of every particle when the smoothness term is off (the
  // tracker's largest cost). default.ini: 64.
  int switch_grid = 0;
  // What the pose estimate is read from. "latent" = f_{x→y}(x̂), the method's estimate (paper).
  // "readout" = the model's pose_readout regression f_{(x,s)→y}(x̂, s_t) of the chosen activity:
  // the tracker supplies activity and latent position (temporal context, disambiguation) and the
  // current observation supplies the detail a 2-D manifold cannot hold. Needs a model trained with
  // a [pose_readout] component; a frame with a missing sensor value falls back to "latent".
  // "readout_mixture" = the posterior mean over activities: Σ_α m_α f^α_{(x,s)→y}(x̂_α, s_t) / Σ m_α
  // with m_α the share of the particle weight on activity α and x̂_α the weighted mean of its
  // particles (the chosen activity keeps x̂); near-identical activities (wave / raise one hand)
  // then blend instead of committing to one.
  // "readout_bayes" = Σ_α w_α q_α(s_t) f^α_{s→y}(s_t) / Σ_α w_α q_α(s_t), q_α(s) the pooled
  // activity density (activity α's share of the kernel mass at s) and w_α the tracker's activity
  // weight (1 - readout_prior_blend) m_α + readout_prior_blend / M. Computed in one pass as
  // Σ_i w_α(i) K(s_t - s_i) y_i / Σ_i w_α(i) K(s_t - s_i) over every activity's frames by the
  // model's grouped pooled readout (CompoundModel::pooled_readout; [train] readout_bandwidth =
  // pooled): readout_prior_blend = 1 is exactly the pooled direct regression and 0 trusts the
  // filter's activity posterior alone.
  PoseEstimate pose_estimate = PoseEstimate::Latent;
  // readout_mixture: activities whose share of the weight is below this are left out (each
  // one costs a readout evaluation per frame; readout_bayes sums over all in one pass).
  double readout_min_mass = 0.01;
  // readout_bayes: blend of the particle mass with a uniform activity weight, in [0, 1].
  double readout_prior_blend = 0;
  // Causal exponential smoothing of the output pose: ŷ_t ← b ŷ_{t-1} + (1 - b) ŷ_t, b in [0, 1).
  // Trades white sensor noise for lag. 0 = none (paper).
  double pose_smoothing = 0;
  // A frame with missing sensor values (pose_estimate != latent): "impute" gives the readouts
  // each missing value as the filter's posterior predictive mean Σ_p w_p f_{x→s}(x_p);
  // "fallback" reports f_{x→y}(x̂) for the frame (the behaviour before 0.4).
  MissingValues missing_values = MissingValues::Impute;
  // impute: a value missing for at most this many consecutive frames keeps its last observed
  // value instead (0 = always the predictive mean).
  int missing_hold_frames = 0;
  // Which activity is reported. "particles" = the vote of the top_fraction highest-weight
  // particles (paper). "hmm" = engine::ActivityHmm over activities: the activity stays with
  // probability hmm_stay per frame, and its evidence at frame t is
  //   log e_α = hmm_evidence_weight · log(K_α(z_t) / N_α) + hmm_filter_weight · log(m_α + 1e-3),
  // K_α(z_t) the kernel mass of activity α's N_α training frames in the pooled readout at the
  // observation feature z_t (a kernel density of the activity, with the pooled bandwidth) and m_α
  // the filter's particle mass. Evidence below the frame's best by more than 30 (log units) is
  // raised to that floor, so no activity is excluded for good by one frame. The pose is then
  // readout_bayes with the HMM posterior in place of the particle mass. Needs pose_estimate =
  // readout_bayes. default.ini: hmm.
  // "bank" = a bank of per-activity particle filters (filter_bank.cpp, docs/method.md "A bank of
  // per-activity filters"): every manifold keeps its n/M particles every frame (resampled within
  // its own block, never across activities), and each filter's predictive likelihood
  //   p(s_t | s_1..t-1, α) = Σ_p w^α_p N(s_t; f^α_{x→s}(x^α_p), Σ^α_s)
  // (the normaliser of its weight update, sensor term only) is the HMM's evidence:
  //   log e_α = bank_evidence_weight · log p(s_t | s_1..t-1, α) + the hmm terms above
  // (hmm_evidence_weight = 0 leaves the density out). Needs pose_estimate = readout_bayes (the
  // pose is the pooled readout weighted by the HMM posterior) or latent (f_{x→y}(x̂)).
  ActivityModel activity_model = ActivityModel::Particles;
  double hmm_stay = 0.999;
  double hmm_evidence_weight = 1.0;
  double hmm_filter_weight = 0.0;
  // activity_model = bank: exponent of each filter's predictive likelihood in the HMM evidence.
  double bank_evidence_weight = 1.0;
  // activity_model = bank: fraction of each filter's particles drawn afresh from its manifold's
  // prior p_pose every frame (so a filter that lost the motion finds it again).
  double bank_refresh = 0.05;
  // activity_model = bank: "fixed" = bank_refresh for every filter; "imm" = the interaction of
  // an IMM filter for this jump model: filter α redraws from its prior the share of its mass
  // that, under the HMM posterior μ of the last frame and each filter's mean switching
  // probability p̄ (the switching prior of eq. 3), switched into α:
  //   q_α = Σ_{β≠α} μ_β p̄_β / (M-1) / (μ_α (1 - p̄_α) + Σ_{β≠α} μ_β p̄_β / (M-1)),
  // at least bank_refresh.
  BankMixing bank_mixing = BankMixing::Fixed;
  // activity_model = bank: what each filter's predictive likelihood integrates. "sensor" =
  // N(s_t; f_{x→s}(x_p), Σ_s), the observation model alone; "update" = the whole log weight of
  // eq. 4 (the sensor term tempered by sensor_weight, times p_pose(x_p)^prior_weight, and the
  // smoothness term if on), i.e. the normaliser of the filter's actual update, which also says
  // whether the filter explains s_t from where its manifold has training poses.
  BankLikelihood bank_likelihood = BankLikelihood::Sensor;
  // "online" (causal, frame by frame; the only mode for streams) or "offline": a recorded
  // sequence at once (CompoundEstimator::estimate_sequence), with forward-backward smoothing of
  // the activity HMM (activity_model = hmm) and the pose smoothing run forward and backward
  // (zero lag). The filter itself is the same causal filter in both modes.
  Mode mode = Mode::Online;

  static const OptionTable<TrackerOptions>& table();
  static std::vector<ParameterSpec> parameters() { return table().specs(); }
  // The config text of a choice ("readout_bayes"), for messages.
  static std::string name(PoseEstimate v);
  // From resolved [tracker] values (every key present; see resolve_parameters).
  static TrackerOptions from(const ParameterValues& values);
  ParameterValues to_values() const;
  // Throws manitrack::Error naming the [tracker] key and the accepted range.
  void validate() const;
};

// Per-frame figures for diagnostics and tests.
struct FilterDiagnostics {
  double max_log_weight = 0;     // before normalisation
  double effective_sample_size = 0;  // 1 / Σ w_i² of the normalised weights
  int switched = 0;              // particles that switched activity this frame
  bool reinitialised = false;
};

class ParticleFilter {
 public:
  // The model must outlive the filter (shared ownership).
  ParticleFilter(std::shared_ptr<const CompoundModel> model, TrackerOptions options);

  // Start of a new sequence: reseeds, forgets the previous estimate; the next step()
  // initialises the particles across all manifolds from their priors.
  void reset(std::uint64_t seed);
  // One frame. `s` has model.sensor_dim entries, NaN = missing (left out of the sensor term).
  // out.activity is the MANIFOLD index (equal to the activity for the compound model).
  void step(const Eigen::Ref<const Eigen::VectorXd>& s, FrameEstimate& out);

  const TrackerOptions& options() const { return options_; }
  const CompoundModel& model() const { return *model_; }
  const FilterDiagnostics& diagnostics() const { return diag_; }

  // activity_model = hmm, per frame: the HMM's log evidence, the pooled readout's log kernel mass
  // and mean pose per activity, each manifold's weighted mean latent (rows; manifold m uses its
  // first latent_dim columns) and the pose before pose_smoothing. The offline mode keeps these
  // for every frame and combines them with the smoothed posterior (CompoundEstimator).
  struct HmmFrame {
    Eigen::VectorXd evidence, log_mass;  // M
    Eigen::MatrixXd means;               // M x d_y
    Eigen::MatrixXd latents;             // M x max d_x
    Eigen::VectorXd raw_pose;            // d_y
    bool complete = false;               // the observation feature had no missing value
  };
  bool uses_hmm() const { return use_hmm_; }
  bool uses_bank() const { return use_bank_; }
  // activity_model = bank, after a step: log p(s_t | s_1..t-1, α) per manifold (M entries; the
  // observed entries of s_t only, 0 for every filter on a frame without observation).
  const Eigen::VectorXd& bank_log_likelihood() const { return bank_loglik_; }
  // activity_model = bank, after a step: the share of each filter's particles drawn from its
  // prior at this frame's propagation (bank_refresh, or the IMM share).
  const Eigen::VectorXd& bank_fresh_share() const { return bank_fresh_; }
  // The last frame's pose before pose_smoothing.
  const Eigen::VectorXd& raw_pose() const { return raw_pose_; }
  const HmmFrame& hmm_frame() const { return frame_; }
  // The readout_bayes pose of a frame for activity posterior `posterior` (M entries).
  void combine_groups(const Eigen::Ref<const Eigen::VectorXd>& posterior, const HmmFrame& frame,
                      Eigen::Ref<Eigen::VectorXd> pose) const;
  // Evidence more than this (log units) below the frame's best is raised to it.
  static constexpr double kEvidenceFloor = 30.0;
  // Particle state after the last step (rows grouped by manifold; see block()).
  const Eigen::MatrixXd& particles() const { return x_; }
  const Eigen::VectorXd& log_weights() const { return logw_; }
  const std::vector<int>& particle_manifolds() const { return manifold_; }
  // First row and row count of manifold `m`'s block.
  Eigen::Index block_start(int m) const { return offset_[m]; }
  Eigen::Index block_size(int m) const { return offset_[m + 1] - offset_[m]; }

 private:
  void initialise();
  void propagate();
  void weight(const Eigen::Ref<const Eigen::VectorXd>& s, bool use_smoothness);
  void estimate(FrameEstimate& out);
  void decide_by_hmm(FrameEstimate& out);
  // activity_model = bank (filter_bank.cpp): resampling and propagation within each filter's
  // block; the per-filter predictive likelihoods of the frame just weighted; the bank's pose
  // from the pooled readout weighted by the HMM posterior (one grouped kernel sum).
  void propagate_bank();
  void bank_evidence();
  void bank_pose(Eigen::Ref<Eigen::MatrixXd> pose);
  void finish_pose(int best, FrameEstimate& out);
  double max_log_weight() const;

  std::shared_ptr<const CompoundModel> model_;
  TrackerOptions options_;
  int m_ = 0;             // manifolds
  Eigen::Index n_ = 0;    // particles
  Eigen::Index dx_ = 0;   // widest latent dimension (buffers are n x dx_)
  Eigen::Index dy_ = 0, ds_ = 0;

  // Per manifold constants of the log terms, computed once.
  struct Terms {
    Eigen::ArrayXd sensor_inv_var, sensor_log_var;  // ds
    Eigen::ArrayXd smooth_inv_var;                  // dy
    double smooth_log_norm = 0;                     // -½ Σ log(2π σ²)
    Eigen::ArrayXd switch_inv_var;                  // dy
    double switch_log_norm = 0;                     // 0 for peak_normalised
    // switch_grid: the squared Mahalanobis distance to y0 at G x G nodes (row = x0 index).
    Eigen::MatrixXd switch_table;
    double lo0 = 0, lo1 = 0, step0 = 1, step1 = 1;
  };
  void tabulate_switching(int m);
  void switching_from_table(int m, Eigen::Index off, Eigen::Index cnt);
  std::vector<Terms> terms_;

  Rng rng_;
  bool started_ = false;
  bool have_previous_ = false;
  Eigen::VectorXd previous_pose_;

  // Particle buffers (double-buffered for resampling).
  Eigen::MatrixXd x_, x_next_;
  std::vector<int> manifold_, manifold_next_;
  std::vector<Eigen::Index> offset_;     // m_+1 block boundaries
  Eigen::VectorXd logw_, weights_, switch_prob_;
  Eigen::MatrixXd pred_s_, pred_y_;      // f_{x→s}, f_{x→y} per particle
  Eigen::VectorXd log_prior_, acc_a_, acc_b_;
  std::vector<Eigen::Index> ancestor_;
  std::vector<char> switched_;
  std::vector<int> target_;
  std::vector<Eigen::Index> count_switch_, count_stay_, cursor_switch_, cursor_stay_;
  std::vector<Eigen::Index> order_;
  std::vector<int> votes_;
  std::vector<double> vote_weight_;
  Eigen::ArrayXd obs_, obs_mask_;        // ds: observed value (0 if missing), 1/0 mask
  // The frame's observation as the readouts see it: observed values, and each missing value
  // imputed by the filter's posterior predictive mean Σ_p w_p f_{x→s}(x_p) (pose_estimate !=
  // latent; see impute_missing()). Missing stays NaN with pose_estimate = latent.
  Eigen::VectorXd completed_;
  bool frame_missing_ = false;     // some value of this frame was missing (before imputation)
  Eigen::VectorXd last_seen_;      // per column: the last observed value
  Eigen::VectorXi missing_for_;    // per column: frames since it was last observed
  void impute_missing();
  Eigen::VectorXd latent_est_;
  // The pose from the readouts (pose_estimate != latent) of a complete observation obs_.
  void read_out_pose(int best, Eigen::Ref<Eigen::MatrixXd> pose);
  Eigen::MatrixXd readout_obs_;   // 1 x d_s observation (readout_bayes)
  Eigen::VectorXd group_weight_;  // readout_bayes: weight of each manifold's frames
  Eigen::MatrixXd readout_in_;           // 1 x (d_x + d_s): [x̂ s_t]
  Eigen::VectorXd mass_, mixture_x_;     // per manifold weight share; one manifold's x̂
  Eigen::MatrixXd mixture_y_;            // 1 x d_y
  FilterDiagnostics diag_;
  // Observation history of the pooled readout (readout_bayes) and the activity HMM.
  data::HistoryBuffer history_;
  Eigen::VectorXd feature_;
  bool use_hmm_ = false;
  ActivityHmm hmm_;
  Eigen::VectorXd log_group_rows_;
  Eigen::MatrixXd group_log_mass_;  // 1 x M
  HmmFrame frame_;
  Eigen::VectorXd raw_pose_;
  // activity_model = bank.
  bool use_bank_ = false;
  bool need_group_sums_ = true;   // the frame's per-activity kernel sums are computed (HmmFrame)
  bool have_group_sums_ = false;  // ... and were, this frame
  Eigen::VectorXd log_sensor_;    // n: the untempered sensor term of each particle
  Eigen::VectorXd bank_loglik_, bank_fresh_, bank_switch_;  // M
  Eigen::VectorXd bank_w_;        // n: weights normalised within each block
};

}  // namespace manitrack::engine
