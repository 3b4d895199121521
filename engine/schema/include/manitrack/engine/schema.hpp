// The engine's own config sections, declared once: [model] [data] [train] [tracker].
//
// Each section is a plain struct whose member initialisers are the defaults, and one
// OptionTable (sdk/options.hpp) that declares every key once: name, member, one-line doc, and a
// range (numbers) or choices (an enum). Everything else follows from the table:
//   <section>_section()   the SectionSpec that validate() checks a config against up front (every
//                         key with file:line and the nearest valid name), that resolved_ini()
//                         prints with every default, and that the model file's config text shows;
//   X::from(values)       resolved values -> the typed struct (choices become enums), plus the
//                         checks that involve more than one key;
//   EngineOptions::from   all four at once from a config, for the code that trains.
// The structs are read by engine/model (TrainOptions), engine/tracking (TrackerOptions), engine/data
// users (DataOptions -> data::FoldOptions) and the apps ([model] method); none of them declares a key.
//
// This library sits below engine/model and engine/tracking (it links config, registry, data and
// the method table of engine/estimator only), so the schema is complete without either of them and
// training reads its sections in one place before any component is built (docs/config.md).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "manitrack/data/dataset.hpp"
#include "manitrack/data/history.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/registry.hpp"
#include "manitrack/sdk/options.hpp"
#include "manitrack/sdk/parameters.hpp"

namespace manitrack::engine {

// ---------------------------------------------------------------------------------------- [model]
// Which method the config trains: any name in the method table (estimator.hpp), e.g. compound,
// global_manifold, nearest_neighbour, direct_regression. Free text, not a choice: methods are
// registered at run time, and validate_configs() checks the name against the table.
struct ModelOptions {
  std::string method = "compound";

  static const OptionTable<ModelOptions>& table();
  static ModelOptions from(const ParameterValues& values);
};
SectionSpec model_section();
// [model] method of `config` (its default when the config does not say).
std::string model_method(const Config& config);

// ----------------------------------------------------------------------------------------- [data]
// How training/test data are built from a named split (manitrack-train --split, manitrack-evaluate):
// observation kind, noise, frame rate, frame step, test order seed. fold_options() is the
// data::FoldOptions these give (the sensor set, joint set and data root stay the source's defaults).
struct DataOptions {
  data::Observation observation = data::Observation::PitchRoll;
  bool noise = false;               // noisy virtual sensors
  std::uint64_t noise_seed = 1;
  double noise_angle_sd = 2;        // degrees, per frame
  double noise_mounting_sd = 5;     // degrees per axis, per recording
  bool calibrate_training = false;  // remove training recordings' mounting offsets (from their mocap)
  double fps = 30;
  int frame_step = 1;
  std::uint64_t order_seed = 1;

  static const OptionTable<DataOptions>& table();
  // From resolved [data] values; throws manitrack::Error naming the key on a value out of range.
  static DataOptions from(const ParameterValues& values);
  data::FoldOptions fold_options() const;
};
SectionSpec data_section();
data::FoldOptions fold_options(const ParameterValues& data_values);

// ---------------------------------------------------------------------------------------- [train]
struct TrainOptions {
  enum class ReadoutInputs { LatentAndSensors, Sensors };
  enum class ReadoutBandwidth { Own, Pooled };
  enum class EvidenceKernel { Density, Product };

  // Activities whose clips start standing, used for y0, as written (comma separated). Empty =
  // automatic: every clip whose first `standing_lead_frames` move at most twice the median speed.
  // from() splits it into standing_activities.
  std::string standing_activities_text;
  int standing_lead_frames = 10;  // frames at the start of a clip averaged into y0
  // Keep every k-th training frame (all components see the thinned set). 1 = all frames (paper).
  // Raise to trade accuracy for training speed; the embedder's own `subsample` is usually better.
  int frame_step = 1;
  // Inputs of the optional pose_readout: [x s] (latent and observation) or s only (a per-activity
  // sensor -> pose regression; the tracker then supplies only the activity).
  ReadoutInputs readout_inputs = ReadoutInputs::LatentAndSensors;
  // pooled: one bandwidth for every readout plus the grouped pooled readout
  // (CompoundModel::pooled_readout).
  ReadoutBandwidth readout_bandwidth = ReadoutBandwidth::Own;
  // readout_bandwidth = pooled: the readouts and the pooled readout keep every k-th of their
  // training frames (speed; the bandwidth is still tuned on all of them). 1 = all.
  int readout_frame_step = 1;
  // readout_bandwidth = pooled: the input of the pooled readout is the observation history
  // [s_{t+o} for o in the offsets] (data/history.hpp) instead of s_t alone ("0"), as written.
  // Online, the tracker builds the same feature from the frames it has seen, so a positive offset
  // (future frames) makes a model for recorded sequences only ([tracker] mode = offline reads them
  // from the sequence; ParticleFilter::set_lookahead).
  // from() parses it into readout_history.
  std::string readout_history_text = "0";
  // readout_bandwidth = pooled: the pooled readout's outputs are [y, s_t]
  // (CompoundModel::pooled_sensor_outputs): the same kernel regression also gives the current
  // observation over the training frames, what a calibrated sensor would read here (the sensor
  // readout), the reference of [tracker] self_calibration = readout. The bandwidth is tuned on y.
  bool sensor_readout = false;
  // readout_bandwidth = pooled: the history of a second, density-only grouped kernel sum
  // (CompoundModel::evidence_density) whose per-activity kernel mass at this feature replaces the
  // pooled readout's as the density evidence of [tracker] activity_model = hmm / bank, so the
  // activity can read motion (e.g. "0,d8": s_t and the direction of the last 8 frames' change)
  // while the pose is read out of readout_history's feature. Its bandwidth is tuned like the
  // pooled readout's (the [pose_readout] plugin on every activity's frames, feature -> pose);
  // evidence_frame_step thins it. Causal offsets only. Empty (the default) = none: the density
  // evidence is the pooled readout's.
  std::string evidence_history_text;
  // evidence_history: the evidence density keeps every k-th of the complete training rows (its
  // cost per tracked frame falls by k; the bandwidth is tuned on all of them), and its kernels
  // are cut at evidence_truncation bandwidths (the [pose_readout] plugin's truncation_radius;
  // 0 = the plugin's own). A density evidence needs fewer rows and a shorter reach than a pose
  // readout: it only has to rank the activities.
  int evidence_frame_step = 1;
  double evidence_truncation = 0;
  // evidence_history: the evidence density's outputs are s_t (CompoundModel::evidence_sensor_outputs),
  // so it also gives a sensor readout on its own feature, the reference of [tracker]
  // self_calibration = evidence.
  bool evidence_sensor_readout = false;
  // evidence_history: the pooled readout's rows also carry the evidence feature's items after
  // readout_history's (e.g. the direction d8; CompoundModel::readout_product_features), so that
  // its kernel can be multiplied by a Gaussian kernel on them (bandwidth: the one tuned on the
  // whole evidence feature) in the same search (SDK capability ReweightedGroupSums): the "readout
  // product", read by [tracker] pose_kernel = product and evidence_kernel = product. Needs
  // evidence_history to begin with readout_history's items.
  bool readout_product = false;
  // evidence_history: how the activity's density is evaluated. "density" = its own grouped kernel
  // sum on the whole feature (CompoundModel::evidence_density, thinned by evidence_frame_step).
  // "product" = the readout product (implies readout_product; no density is fitted): every
  // readout row at the cost of one more distance per row found, but only the rows within the
  // pooled readout's reach of s_t (docs/results.md section 22: better on seen styles, worse on
  // an unseen one).
  EvidenceKernel evidence_kernel = EvidenceKernel::Density;

  // Filled by from():
  std::vector<std::string> standing_activities;
  data::ObservationHistory readout_history;
  std::optional<data::ObservationHistory> evidence_history;  // empty evidence_history_text = none

  bool readout_latent() const { return readout_inputs == ReadoutInputs::LatentAndSensors; }
  bool readout_pooled() const { return readout_bandwidth == ReadoutBandwidth::Pooled; }

  static const OptionTable<TrainOptions>& table();
  // From resolved [train] values; throws manitrack::Error naming the key when a value is out of
  // range or the keys do not go together (readout_history without pooled, ...).
  static TrainOptions from(const ParameterValues& values);
};
SectionSpec train_section();

// -------------------------------------------------------------------------------------- [tracker]
// The [tracker] section. Defaults are the literal method (share/configs/paper.ini); the
// tuned values of share/configs/default.ini are given as "default.ini:" where they differ.
//
// Each option is declared once: the member and its default here, its name, one-line doc and range
// or choices in TrackerOptions::table() (schema.cpp); parameters(), from(), to_values()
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
  enum class SelfCalibration { None, Filter, Readout, Evidence };
  enum class EvidenceCalibration { Shared, Own };
  enum class PoseKernel { Readout, Product };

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
  // G > 0 = tabulated once per manifold over the training embedding's bounding box (plus 10 %
  // margin; clamped outside): on a G x G grid, interpolated bilinearly, for 2-D manifolds; on a
  // G x G x G grid, interpolated trilinearly, for 3-D ones (G^3 doubles: 2 MiB a manifold at
  // G = 64; G^3 may not exceed kMaxSwitchNodes3d); other dimensions stay exact. It saves the
  // d_y-output pose regression of every particle when the smoothness term is off (the
  // tracker's largest cost). default.ini: 64.
  int switch_grid = 0;
  // Nodes of one 3-D switch_grid table at most (G <= 128: 16 MiB of doubles per manifold).
  static constexpr long long kMaxSwitchNodes3d = 128LL * 128 * 128;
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
  // Online self-calibration of the test recording's sensors. A sensor strapped to a limb sits a
  // few degrees off the segment it was calibrated on (a mounting offset, new at every remount);
  // training data are calibrated against their motion capture ([data] calibrate_training), a
  // live stream has no motion capture. "readout" and "filter" estimate each column's offset as
  // the stream goes: after every frame the residual r_j = s_j - ŝ_j between the raw observation
  // and a reference ŝ (clipped to ±self_calibration_clip) enters an exponentially forgetting
  // mean, b_j = Σ_k λ^(t-k) r_j,k / (Σ_k λ^(t-k) + P), λ = 2^(-1/self_calibration_halflife),
  // P = self_calibration_prior pseudo-frames of zero offset (shrinks the estimate while little
  // has been seen); the next frame's observation is s - b before anything else sees it (the
  // sensor term, the readouts' history, the activity evidence; evidence_calibration = own gives
  // the evidence density offsets of its own). The reference: "readout" = the
  // model's sensor readout at this frame's (calibrated) feature, the kernel-weighted mean of the
  // calibrated training readings that look like it (needs a model trained with [train]
  // sensor_readout = true); "filter" = the filter's posterior predictive mean Σ_p w_p f_{x→s}(x_p).
  // Either reference is pulled towards the observation it explains, so the estimate converges
  // at the rate the model disagrees with the offset, not in one frame; the forgetting follows a
  // remount. "evidence" = as "readout", the kernel regression of the calibrated training readings
  // on the evidence density's feature ([train] evidence_sensor_readout = true; needs the density
  // to be read: activity_model = hmm or bank with hmm_evidence_weight > 0). Causal: no future
  // frame is used. "none" (paper) = raw values. docs/method.md
  // "Online self-calibration".
  SelfCalibration self_calibration = SelfCalibration::None;
  double self_calibration_halflife = 34;  // frames
  double self_calibration_prior = 20;     // frames of zero offset
  double self_calibration_clip = 20;      // observation units (degrees for pitch/roll)
  // The observation the evidence density reads ([train] evidence_history): "shared" = calibrated
  // as everything else (self_calibration); "own" = by offsets of its own, estimated the same way
  // from the residual to the evidence density's sensor readout on its feature ([train]
  // evidence_sensor_readout = true), while the filter and the pose keep self_calibration's. The
  // two references disagree on what a calibrated sensor reads: one from s_t, one from [s_t, dir_8].
  EvidenceCalibration evidence_calibration = EvidenceCalibration::Shared;
  // activity_model = hmm, pose_estimate = readout_bayes: the kernel the pose is read out with.
  // "readout" = the pooled readout's on readout_history's feature; "product" = the readout
  // product ([train] readout_product: that kernel times a Gaussian kernel on the evidence
  // feature's further items, e.g. the direction of the last 8 frames), so the pose reads how the
  // sensors move as well as where they are. The self-calibration reference and the activity
  // evidence keep their own kernels.
  PoseKernel pose_kernel = PoseKernel::Readout;
  // The readout product's direction bandwidth is this times the one tuned on the whole evidence
  // feature (CompoundModel::readout_product_bandwidth): that one was tuned with the evidence
  // density's wider kernel on s_t, while the product's s_t part is the pooled readout's
  // narrower one. default.ini: 2.2 (inner folds, docs/results.md section 22b).
  double product_bandwidth_scale = 1.0;
  // Which activity is reported. "particles" = the vote of the top_fraction highest-weight
  // particles (paper). "hmm" = engine::ActivityHmm over activities: the activity stays with
  // probability hmm_stay per frame, and its evidence at frame t is
  //   log e_α = hmm_evidence_weight · log(K_α(z_t) / N_α) + hmm_filter_weight · log(m_α + 1e-3),
  // K_α(z_t) the kernel mass of activity α's N_α training frames in the pooled readout at the
  // observation feature z_t (a kernel density of the activity, with the pooled bandwidth) and m_α
  // the filter's particle mass; a model trained with [train] evidence_history reads K_α from its
  // evidence density (CompoundModel::evidence_density) at that history's feature instead, the pose
  // still from the pooled readout. Evidence below the frame's best by more than 30 (log units) is
  // raised to that floor, so no activity is excluded for good by one frame. The pose is then
  // readout_bayes with the HMM posterior in place of the particle mass. Needs pose_estimate =
  // readout_bayes. default.ini: hmm (evidence density on [s_t, dir_8], λ_e = λ_f = 1).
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
SectionSpec tracker_section();

// ----------------------------------------------------------------------------------- [sensor_fit]
// The pose every method estimates, moved toward what the sensors read through the body's forward
// kinematics (data/sensor_fit.hpp, docs/method.md "Fitting the pose to the sensors"): any method
// (the compound tracker, the baselines) can take it, so it is an engine section, applied by
// engine/model's SensorFitEstimator around the trained method. fraction = 0 (the default) is off.
// The test sensors' mounting offsets are estimated first, online (self_calibration = forward):
// each column's residual between the raw reading and h(estimate), a forgetting mean (data
// SelfCalibration) removed before the fit.
struct SensorFitOptions {
  enum class Gain { Fixed, Adaptive };
  double fraction = 0;         // 0 = off; 1 = every sensed segment turned until its sensor reads s
  // fixed: every sensor at `fraction`; adaptive: per sensor the gain of a scalar Wiener filter,
  // 1 - (2 sensor_noise²) / E[θ²], θ the angle between the read and the estimate's up direction
  // (E a forgetting mean with the calibration's half-life and its prior pseudo-frames at the noise
  // level), at most `fraction`: a sensor whose residual is no larger than its noise leaves the
  // estimate alone.
  Gain gain = Gain::Fixed;
  double sensor_noise = 2;     // degrees per angle and frame (the synthetic sensors' noise)
  // An offline method's recorded sequence (estimate_sequence): forward = the online pass over it;
  // two_sided = offsets and E[θ²] from a forgetting mean over past and future frames (Σ λ^|t-k|).
  // Causal methods always take the forward pass (their sequence equals their online estimates).
  enum class OfflinePass { Forward, TwoSided };
  OfflinePass offline_pass = OfflinePass::Forward;
  bool self_calibration = true;
  double self_calibration_halflife = 34;
  double self_calibration_prior = 20;
  double self_calibration_clip = 20;

  static const OptionTable<SensorFitOptions>& table();
  static SensorFitOptions from(const ParameterValues& values);
  static SensorFitOptions from(const Config& config);
  bool enabled() const { return fraction > 0; }
};
SectionSpec sensor_fit_section();

// ------------------------------------------------------------------------------- all four at once
// Every engine section, in the order resolved_ini() prints them: [model], [data], [train], [tracker],
// [sensor_fit].
std::vector<SectionSpec> engine_sections();

// The four sections of a config, parsed (defaults filled in, every value checked; errors name
// file:line). What the code that trains reads, once.
struct EngineOptions {
  ModelOptions model;
  DataOptions data;
  TrainOptions train;
  TrackerOptions tracker;
  static EngineOptions from(const Config& config);
};

// The sections to validate `config` against: engine_sections(), plus those a method of the method
// table declares for itself when the config has them (MethodEntry::sections; e.g. the baseline's
// [direct_regression], baselines.hpp, whose keys depend on the regressor plugin it names).
std::vector<SectionSpec> config_sections(const Config& config, const PluginRegistry& registry);

// A config to check before any data are read, and how messages name it ("" for the one
// config of manitrack-train, "--methods item 'rbf'" for an evaluation column).
struct LabelledConfig {
  std::string label;
  const Config* config = nullptr;
  std::string method;  // the method it trains; "" = its [model] method
};

// Up-front validation, the same in every app that trains: for each config, validate()
// against config_sections() (with the five compound roles required when [model] method is
// compound or global_manifold), the method name, the checks of the engine sections that involve
// more than one key (EngineOptions::from), and then a trial construction of every chosen plugin
// with its parameters (role and per-activity sections), so that the range checks plugins make in
// their constructors fail now, not after minutes of loading and training. Throws one
// manitrack::Error listing every problem of every config, one per line, each starting with the
// label (when given) and file:line; identical lines are listed once.
void validate_configs(const std::vector<LabelledConfig>& configs, const PluginRegistry& registry);

}  // namespace manitrack::engine
