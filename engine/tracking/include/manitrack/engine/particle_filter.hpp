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
#include "manitrack/data/self_calibration.hpp"
#include "manitrack/engine/activity_hmm.hpp"
#include "manitrack/engine/compound_model.hpp"
#include "manitrack/engine/estimator.hpp"
#include "manitrack/engine/schema.hpp"
#include "manitrack/sdk/capabilities.hpp"
#include "manitrack/sdk/parameters.hpp"
#include "manitrack/sdk/plugin.hpp"

namespace manitrack::engine {

// The [tracker] section, TrackerOptions, is declared with the other engine sections in
// engine/schema (schema.hpp): every option once, with its doc and range or choices.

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
  // self_calibration != none: the offset each sensor column is believed to carry, as subtracted
  // from the next frame's observation (zeros before the first frame and with self_calibration =
  // none).
  Eigen::VectorXd sensor_offsets() const;
  // evidence_calibration = own: the offsets the evidence density's observation is corrected by
  // (zeros otherwise).
  Eigen::VectorXd evidence_sensor_offsets() const { return evidence_calibration_.offsets(); }
  // A model whose readout history reads future frames ([train] readout_history with positive
  // offsets, e.g. -6,0,6) tracks recorded sequences only: the offline pass hands the filter the
  // whole (raw) sequence first; the t-th step() after reset() is frame t of it. Future frames
  // enter the feature with the current self-calibration offsets removed, missing values missing.
  void set_lookahead(const Eigen::Ref<const Eigen::MatrixXd>& sequence);
  void clear_lookahead() { lookahead_.resize(0, 0); }
  bool needs_lookahead() const {
    return options_.pose_estimate == TrackerOptions::PoseEstimate::ReadoutBayes && !model_->readout_history.causal();
  }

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
    // The readout product's sums of this frame (when the tracker reads one), and whether the pose
    // reads them (pose_kernel = product, and some activity has mass; false: the pose reads
    // log_mass/means). With product true, the pose columns of `means` are not computed (only the
    // sensor columns, the calibration reference's).
    bool product = false;
    Eigen::VectorXd product_log_mass;  // M
    Eigen::MatrixXd product_means;     // M x pooled_output_dim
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
  // The switching prior's squared Mahalanobis distance (f_{x→y}(x) - y0)ᵀ Σ⁻¹ (f_{x→y}(x) - y0)
  // of manifold m at latent point x (latent_dim entries) as the filter evaluates it: from its
  // switch_grid table when it has one, else exactly. For tests of the tables' accuracy.
  double switching_distance(int m, const Eigen::Ref<const Eigen::RowVectorXd>& x) const;
  // Whether manifold m's switching distance is tabulated (switch_grid > 0 and d_x = 2 or 3).
  bool switching_tabulated(int m) const { return terms_[static_cast<std::size_t>(m)].tabulated(); }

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
    // ... or, for a 3-D manifold, at G x G x G nodes: node (i, j, k) at (i G + j) G + k, NaN
    // until a particle first lands in a cell the node bounds (tabulate_switching_3d).
    std::vector<double> switch_volume;
    Eigen::Index volume_nodes = 0;  // G of switch_volume
    double lo2 = 0, step2 = 1;
    bool tabulated() const { return switch_table.size() > 0 || !switch_volume.empty(); }
  };
  void tabulate_switching(int m);
  void tabulate_switching_3d(int m);
  void switching_from_table(int m, Eigen::Index off, Eigen::Index cnt);
  void switching_from_volume(int m, Eigen::Index off, Eigen::Index cnt);
  Eigen::RowVector3d volume_node(int m, Eigen::Index n) const;
  Eigen::VectorXd distance_to_standing(int m, const Eigen::MatrixXd& fy) const;
  struct Cell3 {  // a particle's cell in a 3-D table (see switching_from_volume)
    Eigen::Index base;
    double f[3];
  };
  std::vector<Cell3> cells_;
  std::vector<Eigen::Index> pending_;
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
  // self_calibration (TrackerOptions::self_calibration): the offsets' forgetting mean, the
  // observation with the current offsets removed and this frame's reference ŝ (d_s).
  data::SelfCalibration calibration_;
  Eigen::VectorXd calibrated_obs_, sensor_reference_;
  bool reference_from_readout_ = false;  // self_calibration = readout
  bool reference_ready_ = false;         // this frame's pooled group sums are in frame_
  Eigen::MatrixXd pooled_out_;           // 1 x pooled_output_dim (pose, then sensors)
  Eigen::VectorXd combined_pose_;        // d_y: the vote's pose from the group sums
  void update_offsets(const Eigen::Ref<const Eigen::VectorXd>& s);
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
  // A readout history with future frames (offline models): the recorded sequence they come from.
  Eigen::MatrixXd lookahead_;
  void build_feature();
  void push_lookahead_feature();  // build_feature with a readout history that reads future frames
  bool use_hmm_ = false;
  ActivityHmm hmm_;
  Eigen::VectorXd log_group_rows_;
  Eigen::MatrixXd group_log_mass_;  // 1 x M
  // The model's evidence density ([train] evidence_history), when the HMM's density term reads
  // it: its own history of the observation and per-activity kernel sums.
  bool use_evidence_density_ = false;
  bool reference_from_evidence_ = false;  // self_calibration = evidence
  bool own_evidence_calibration_ = false;  // evidence_calibration = own
  data::SelfCalibration evidence_calibration_;
  Eigen::VectorXd evidence_input_, evidence_reference_, offsets_, evidence_offsets_;  // d_s
  // The evidence density's sensor readout of this frame (false before it was computed).
  bool evidence_sensor_reference(Eigen::Ref<Eigen::VectorXd> reference) const;
  static bool mix_by_mass(const Eigen::Ref<const Eigen::VectorXd>& log_mass, const Eigen::Ref<const Eigen::MatrixXd>& means,
                          Eigen::Ref<Eigen::VectorXd> out);
  bool evidence_ready_ = false;           // the evidence density's sums were computed this frame
  data::HistoryBuffer evidence_history_;
  Eigen::VectorXd evidence_feature_;
  Eigen::MatrixXd evidence_obs_, evidence_log_mass_, evidence_means_;  // 1 x d_e, 1 x M, M x 1
  Eigen::VectorXd log_evidence_rows_;
  // The readout product (CompoundModel::readout_product_features), read for the pose
  // (pose_kernel = product) and/or as the activity's density (evidence_kernel = product): the
  // pooled readout's reweighted sums (null when neither reads it), the readout's part of the
  // evidence feature (product_lead_ values; the rest is the product's), -1/(2 h^2), and whether
  // this frame's product sums (in frame_.product_log_mass / product_means) have mass.
  const ReweightedGroupSums* reweighted_ = nullptr;
  bool pose_from_product_ = false;
  bool use_evidence_history_ = false;  // the evidence history is kept (density or product)
  Eigen::Index product_lead_ = 0;
  double product_scale_ = 0;
  bool product_ready_ = false;
  // The frame's pooled readout group sums (group_log_mass_, frame_.means) and, with the readout
  // product, its sums in the same search.
  void pooled_group_sums();
  // The HMM's density term of this frame: weight · (log K_α - log N_α), or false when the frame
  // has no density (a missing value the imputation could not fill).
  bool add_density_evidence();
  HmmFrame frame_;
  Eigen::MatrixXd latent_centres_;  // M x max d_x: each manifold's mean training latent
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
