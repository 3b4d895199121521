#include "manitrack/engine/schema.hpp"

#include <algorithm>
#include <cctype>
#include <sstream>

#include "manitrack/engine/estimator.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::engine {
namespace {

// "a, b ,c" -> {"a", "b", "c"} (blank items dropped).
std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::string cur;
  auto flush = [&] {
    auto b = cur.find_first_not_of(" \t");
    auto e = cur.find_last_not_of(" \t");
    if (b != std::string::npos) out.push_back(cur.substr(b, e - b + 1));
    cur.clear();
  };
  for (char c : text) {
    if (c == ',') flush();
    else cur += c;
  }
  flush();
  return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------- [model]

const OptionTable<ModelOptions>& ModelOptions::table() {
  static const OptionTable<ModelOptions> t = OptionTable<ModelOptions>("[model]").text(
      "method", &ModelOptions::method,
      "the method trained: compound | global_manifold | nearest_neighbour | direct_regression");
  return t;
}

ModelOptions ModelOptions::from(const ParameterValues& values) { return table().parse(values); }

SectionSpec model_section() { return {"model", ModelOptions::table().specs(), "which method this config trains"}; }

std::string model_method(const Config& config) {
  return ModelOptions::from(section_values(config, model_section())).method;
}

// ----------------------------------------------------------------------------------------- [data]

const OptionTable<DataOptions>& DataOptions::table() {
  using D = DataOptions;
  using data::Observation;
  static const OptionTable<D> t =
      OptionTable<D>("[data]")
          .choice("observation", &D::observation,
                  {{"pitch-roll", Observation::PitchRoll}, {"gravity", Observation::Gravity}},
                  "sensor observation: pitch-roll (2 per sensor, the paper's) or gravity (3 per sensor)")
          .flag("noise", &D::noise, "noisy virtual sensors (per-frame angle noise + mounting offset)")
          .integer("noise_seed", &D::noise_seed, "seed of the sensor noise")
          .real("noise_angle_sd", &D::noise_angle_sd, "per-frame Gaussian noise on every angle, degrees", "[0, )")
          .real("noise_mounting_sd", &D::noise_mounting_sd, "per-recording mounting offset, degrees per axis", "[0, )")
          .real("fps", &D::fps, "frame rate every recording is brought to (0 = each file's own)", "[0, )")
          .integer("frame_step", &D::frame_step, "keep every k-th frame of every recording (quick runs)", "[1, )")
          .integer("order_seed", &D::order_seed, "seed of the activity order in test sequences")
          .flag("calibrate_training", &D::calibrate_training,
                "remove each training recording's sensor mounting offsets, estimated from its motion capture "
                "(test data stay as read; docs/data.md)");
  return t;
}

DataOptions DataOptions::from(const ParameterValues& values) { return table().parse(values); }

data::FoldOptions DataOptions::fold_options() const {
  data::FoldOptions o;
  o.observation = observation;
  o.noise.enabled = noise;
  o.noise.seed = noise_seed;
  o.noise.angle_sd_deg = noise_angle_sd;
  o.noise.mounting_sd_deg = noise_mounting_sd;
  o.fps = fps;
  o.frame_step = frame_step;
  o.calibrate_training = calibrate_training;
  o.order_seed = order_seed;
  return o;
}

SectionSpec data_section() {
  return {"data", DataOptions::table().specs(), "how recordings are built from the mocap files"};
}

data::FoldOptions fold_options(const ParameterValues& data_values) {
  return DataOptions::from(data_values).fold_options();
}

// ---------------------------------------------------------------------------------------- [train]

const OptionTable<TrainOptions>& TrainOptions::table() {
  using T = TrainOptions;
  static const OptionTable<T> t =
      OptionTable<T>("[train]")
          .text("standing_activities", &T::standing_activities_text,
                "activities whose clips start standing, for y0 (comma separated; empty = automatic)")
          .integer("standing_lead_frames", &T::standing_lead_frames, "frames at the start of a clip averaged into y0",
                   "[1, )")
          .integer("frame_step", &T::frame_step, "keep every k-th training frame for every component (1 = all)", "[1, )")
          .choice("readout_inputs", &T::readout_inputs,
                  {{"latent+sensors", ReadoutInputs::LatentAndSensors}, {"sensors", ReadoutInputs::Sensors}},
                  "inputs of the optional [pose_readout]: latent+sensors = [x s], sensors = s only")
          .choice("readout_bandwidth", &T::readout_bandwidth,
                  {{"own", ReadoutBandwidth::Own}, {"pooled", ReadoutBandwidth::Pooled}},
                  "own = each activity's readout tunes its bandwidth; pooled = one scalar bandwidth, tuned on all "
                  "activities' frames, for every readout, plus the grouped pooled readout of pose_estimate = "
                  "readout_bayes (needs readout_inputs = sensors and a plugin with bandwidth_rule = fixed, e.g. "
                  "nadaraya_watson)")
          .integer("readout_frame_step", &T::readout_frame_step,
                   "readout_bandwidth = pooled: the readouts and the pooled readout keep every k-th training frame "
                   "(their cost per tracked frame falls by k; the bandwidth is tuned on every frame)",
                   "[1, )")
          .text("readout_history", &T::readout_history_text,
                "readout_bandwidth = pooled: frame offsets of the pooled readout's input, e.g. '0,-4,-8' = "
                "[s_t, s_t-4, s_t-8] ('0' = the current frame alone; a positive offset reads future frames: the model "
                "then tracks recorded sequences only, [tracker] mode = offline), and direction items dL, e.g. "
                "'0,-4,-8,d8' (the unit direction of s_t - s_t-8; docs/method.md \"Observation history\")")
          .flag("sensor_readout", &T::sensor_readout,
                "readout_bandwidth = pooled: the pooled readout also gives the current reading s_t (outputs [y, s_t]), the "
                "reference of [tracker] self_calibration = readout")
          .text("evidence_history", &T::evidence_history_text,
                "readout_bandwidth = pooled: history of a density-only grouped kernel sum whose per-activity mass "
                "is the density evidence of [tracker] activity_model = hmm / bank instead of the pooled readout's, "
                "e.g. '0,d8' (causal offsets and direction items; empty = none, the pooled readout's density)")
          .integer("evidence_frame_step", &T::evidence_frame_step,
                   "evidence_history: the evidence density keeps every k-th complete training row (its cost per "
                   "tracked frame falls by k; the bandwidth is tuned on every row)",
                   "[1, )")
          .real("evidence_truncation", &T::evidence_truncation,
                "evidence_history: the evidence density's kernel cut-off in bandwidths (sets the [pose_readout] "
                "plugin's truncation_radius for it; 0 = the plugin's own)",
                "[0, )")
          .flag("evidence_sensor_readout", &T::evidence_sensor_readout,
                "evidence_history: the evidence density's outputs are s_t, a sensor readout on its feature (the "
                "reference of [tracker] self_calibration = evidence)")
          .flag("readout_product", &T::readout_product,
                "evidence_history: the pooled readout's rows also carry the evidence feature's items after "
                "readout_history's, for a product kernel in the readout's own search ([tracker] pose_kernel = "
                "product, evidence_kernel = product; needs evidence_history to begin with readout_history's items)")
          .choice("evidence_kernel", &T::evidence_kernel,
                  {{"density", EvidenceKernel::Density}, {"product", EvidenceKernel::Product}},
                  "evidence_history: density = its own kernel sum on the whole feature (thinned by "
                  "evidence_frame_step); product = the readout product (readout_product), over the pooled "
                  "readout's rows within its reach");
  return t;
}

TrainOptions TrainOptions::from(const ParameterValues& values) {
  TrainOptions o = table().parse(values);
  o.standing_activities = split_list(o.standing_activities_text);
  o.readout_history = data::ObservationHistory::parse(o.readout_history_text, "[train] readout_history");
  if (!o.readout_history.is_current_only() && !o.readout_pooled())
    throw Error("[train] readout_history = " + o.readout_history.to_string() +
                ": needs readout_bandwidth = pooled (the history is the pooled readout's input).");
  if (!o.evidence_history_text.empty()) {
    o.evidence_history = data::ObservationHistory::parse(o.evidence_history_text, "[train] evidence_history");
    if (!o.readout_pooled())
      throw Error("[train] evidence_history = " + o.evidence_history->to_string() +
                  ": needs readout_bandwidth = pooled (the evidence density shares its training rows and tuning).");
    if (o.evidence_history->to_string() == o.readout_history.to_string())
      throw Error("[train] evidence_history = " + o.evidence_history->to_string() +
                  " is readout_history: the pooled readout's own kernel sums already are that density evidence; "
                  "leave evidence_history empty");
    if (!o.evidence_history->causal())
      throw Error("[train] evidence_history = " + o.evidence_history->to_string() + " reads " +
                  std::to_string(o.evidence_history->future()) +
                  " future frames; the evidence density takes causal offsets (<= 0) and direction items only.");
  }
  if (o.evidence_kernel == EvidenceKernel::Product) o.readout_product = true;
  if (o.readout_product) {
    const std::string key = o.evidence_kernel == EvidenceKernel::Product ? "evidence_kernel = product" : "readout_product = true";
    if (!o.evidence_history)
      throw Error("[train] " + key + ": there is no evidence history to take the product with: set "
                  "[train] evidence_history (e.g. 0,d8)");
    if (!o.evidence_history->extends(o.readout_history))
      throw Error("[train] " + key + ": evidence_history = " + o.evidence_history->to_string() +
                  " must begin with readout_history's items (" + o.readout_history.to_string() +
                  "), whose kernel is the pooled readout's; e.g. evidence_history = " + o.readout_history.to_string() +
                  ",d8");
  }
  if (o.evidence_kernel == EvidenceKernel::Product) {
    if (o.evidence_frame_step != 1 || o.evidence_truncation > 0 || o.evidence_sensor_readout)
      throw Error(std::string("[train] evidence_kernel = product sums over the pooled readout's rows within its "
                              "reach, so ") +
                  (o.evidence_frame_step != 1 ? "evidence_frame_step"
                                              : o.evidence_truncation > 0 ? "evidence_truncation" : "evidence_sensor_readout") +
                  " has nothing to set (readout_frame_step, the [pose_readout] truncation_radius and sensor_readout "
                  "apply); remove it");
  }
  if (!o.evidence_history && (o.evidence_frame_step != 1 || o.evidence_truncation > 0 || o.evidence_sensor_readout))
    throw Error(std::string("[train] ") +
                (o.evidence_frame_step != 1 ? "evidence_frame_step"
                                            : o.evidence_truncation > 0 ? "evidence_truncation" : "evidence_sensor_readout") +
                " is set, but there is no evidence density to apply it to: set [train] evidence_history (e.g. 0,d8)");
  if (o.sensor_readout && !o.readout_pooled())
    throw Error("[train] sensor_readout = true: needs readout_bandwidth = pooled (it shares the pooled readout's "
                "input and bandwidth).");
  if (o.readout_pooled() && o.readout_latent()) {
    throw Error("[train] readout_bandwidth = pooled: expected readout_inputs = sensors (latent coordinates differ "
                "between activities, so one bandwidth cannot serve them all)");
  }
  return o;
}

SectionSpec train_section() { return {"train", TrainOptions::table().specs(), "how the compound model is trained"}; }

// -------------------------------------------------------------------------------------- [tracker]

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
                   "manifolds) or a G x G x G grid (3-D manifolds, G <= 128), G >= 2",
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
          .choice("self_calibration", &O::self_calibration,
                  {{"none", SelfCalibration::None}, {"filter", SelfCalibration::Filter},
                   {"readout", SelfCalibration::Readout}, {"evidence", SelfCalibration::Evidence}},
                  "online self-calibration of the sensors: none = raw values (paper); readout / filter = each "
                  "column's mounting offset estimated from the residual to the model's sensor readout / the "
                  "filter's predictive mean, forgetting, and subtracted; evidence = as readout, on the evidence "
                  "density's feature ([train] evidence_sensor_readout)")
          .real("self_calibration_halflife", &O::self_calibration_halflife,
                "self_calibration: half-life of the forgetting mean of the residuals, frames", "(0, )")
          .real("self_calibration_prior", &O::self_calibration_prior,
                "self_calibration: pseudo-frames of zero offset in the mean (shrinks early estimates)", "[0, )")
          .real("self_calibration_clip", &O::self_calibration_clip,
                "self_calibration: a frame's residual is clipped to +-this (observation units)", "(0, )")
          .choice("pose_kernel", &O::pose_kernel, {{"readout", PoseKernel::Readout}, {"product", PoseKernel::Product}},
                  "activity_model = hmm: the pose's kernel sums: readout = the pooled readout's on its feature; "
                  "product = the readout product ([train] readout_product: times a Gaussian kernel on the evidence "
                  "feature's further items, e.g. d8)")
          .real("product_bandwidth_scale", &O::product_bandwidth_scale,
                "multiplies the readout product's direction bandwidth (the one tuned on the whole evidence feature)",
                "(0, )")
          .choice("evidence_calibration", &O::evidence_calibration,
                  {{"shared", EvidenceCalibration::Shared}, {"own", EvidenceCalibration::Own}},
                  "the observation of the evidence density ([train] evidence_history): shared = calibrated as the "
                  "filter's (self_calibration); own = by its own offsets, from the residual to the evidence "
                  "density's sensor readout ([train] evidence_sensor_readout)")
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
  // No evidence at all: the HMM would report its first activity forever. (A model file that stores
  // this was trained when weight 0 still let a kernel-support gate through, results.md section 19.)
  const bool bank = activity_model == ActivityModel::Bank;
  if ((bank || activity_model == ActivityModel::Hmm) && !(hmm_evidence_weight > 0) && !(hmm_filter_weight > 0) &&
      !(bank && bank_evidence_weight > 0))
    throw Error(std::string("[tracker] activity_model = ") + (bank ? "bank" : "hmm") +
                ": hmm_evidence_weight and hmm_filter_weight" + (bank ? ", bank_evidence_weight" : "") +
                " are all 0, so the HMM hears no evidence and would report its first activity forever; set "
                "hmm_evidence_weight > 0 (the activity densities) or hmm_filter_weight > 0 (the filter's particle "
                "mass)" + (bank ? " or bank_evidence_weight > 0" : "") +
                ". A model file that stores this was trained before weight 0 meant no density term: retrain it.");
  if (activity_model == ActivityModel::Bank && pose_estimate != PoseEstimate::ReadoutBayes &&
      pose_estimate != PoseEstimate::Latent)
    throw Error("[tracker] activity_model = bank: needs pose_estimate = readout_bayes (the pooled readout weighted "
                "by the HMM posterior) or latent, found pose_estimate = " + name(pose_estimate));
}

SectionSpec tracker_section() {
  return {"tracker", TrackerOptions::parameters(), "the switching particle filter (docs/method.md, Tracking: eq. 1-4)"};
}

// ------------------------------------------------------------------------------------ [sensor_fit]

const OptionTable<SensorFitOptions>& SensorFitOptions::table() {
  using O = SensorFitOptions;
  static const OptionTable<O> t =
      OptionTable<O>("[sensor_fit]")
          .real("fraction", &O::fraction,
                "share of the way each sensed segment is turned toward what its sensor reads (forward "
                "kinematics of the estimate; 0 = off, 1 = the sensor reads exactly the observation)",
                "[0, 1]")
          .choice("gain", &O::gain, {{"fixed", SensorFitOptions::Gain::Fixed}, {"adaptive", SensorFitOptions::Gain::Adaptive}},
                  "fixed = every sensor turned by fraction; adaptive = per sensor 1 - 2 sensor_noise^2 / E[residual "
                  "angle^2] (a Wiener gain; forgetting mean), at most fraction")
          .real("sensor_noise", &O::sensor_noise, "gain = adaptive: the sensors' noise, degrees per angle and frame",
                "(0, )")
          .choice("offline_pass", &O::offline_pass,
                  {{"forward", SensorFitOptions::OfflinePass::Forward},
                   {"two_sided", SensorFitOptions::OfflinePass::TwoSided}},
                  "an offline method's recorded sequence: forward = the online pass; two_sided = the offsets and "
                  "the adaptive gain from past and future frames")
          .flag("self_calibration", &O::self_calibration,
                "estimate the test sensors' mounting offsets online (forgetting mean of the residual to the "
                "estimate's forward-kinematics reading) and remove them before the fit")
          .real("self_calibration_halflife", &O::self_calibration_halflife,
                "self_calibration: half-life of the forgetting mean of the residuals, frames", "(0, )")
          .real("self_calibration_prior", &O::self_calibration_prior,
                "self_calibration: pseudo-frames of zero offset in the mean (shrinks early estimates)", "[0, )")
          .real("self_calibration_clip", &O::self_calibration_clip,
                "self_calibration: a frame's residual is clipped to +-this (observation units)", "(0, )");
  return t;
}

SensorFitOptions SensorFitOptions::from(const ParameterValues& values) { return table().parse(values); }

SensorFitOptions SensorFitOptions::from(const Config& config) {
  return from(section_values(config, sensor_fit_section()));
}

SectionSpec sensor_fit_section() {
  return {"sensor_fit", SensorFitOptions::table().specs(),
          "the estimated pose turned toward the sensors' readings (forward kinematics), any method"};
}

// ------------------------------------------------------------------------------- all four at once

std::vector<SectionSpec> engine_sections() {
  return {model_section(), data_section(), train_section(), tracker_section(), sensor_fit_section()};
}

EngineOptions EngineOptions::from(const Config& config) {
  EngineOptions o;
  o.model = ModelOptions::from(section_values(config, model_section()));
  o.data = DataOptions::from(section_values(config, data_section()));
  o.train = TrainOptions::from(section_values(config, train_section()));
  o.tracker = TrackerOptions::from(section_values(config, tracker_section()));
  // Refused before any training time is spent: a calibration reference the model will not have.
  const bool product = o.train.evidence_kernel == TrainOptions::EvidenceKernel::Product;
  const bool evidence_readout =
      o.train.evidence_history && (product ? o.train.sensor_readout : o.train.evidence_sensor_readout);
  if (o.tracker.pose_kernel == TrackerOptions::PoseKernel::Product && !o.train.readout_product)
    throw Error("[tracker] pose_kernel = product: needs the readout product: set [train] readout_product = true (with "
                "an evidence_history such as 0,d8), or use pose_kernel = readout");
  if (product && o.tracker.evidence_calibration == TrackerOptions::EvidenceCalibration::Own)
    throw Error("[tracker] evidence_calibration = own: with [train] evidence_kernel = product the evidence's s_t "
                "part is the pooled readout's query, calibrated by self_calibration (and the direction items do not "
                "move with a constant offset): nothing is left to calibrate apart; use evidence_calibration = shared");
  if (product && o.tracker.self_calibration == TrackerOptions::SelfCalibration::Evidence && !o.train.sensor_readout)
    throw Error("[tracker] self_calibration = evidence: with [train] evidence_kernel = product the reference is the "
                "pooled readout's sensor readout reweighted by the product kernel; set [train] sensor_readout = true");
  if (o.tracker.self_calibration == TrackerOptions::SelfCalibration::Evidence && !evidence_readout)
    throw Error("[tracker] self_calibration = evidence: needs [train] evidence_history (e.g. 0,d8) and "
                "evidence_sensor_readout = true (the evidence density's sensor readout is its reference)");
  if (o.tracker.evidence_calibration == TrackerOptions::EvidenceCalibration::Own && o.train.evidence_history &&
      !o.train.evidence_sensor_readout)
    throw Error("[tracker] evidence_calibration = own: needs [train] evidence_sensor_readout = true (the evidence "
                "density's sensor readout is its reference), or use evidence_calibration = shared");
  // Refused before any training time is spent: the filter could not read the future online.
  if (!o.train.readout_history.causal() && o.tracker.mode != TrackerOptions::Mode::Offline) {
    const auto e = config.get("train", "readout_history");
    throw Error((e ? location(*e) + ": " : std::string()) + "[train] readout_history = " +
                o.train.readout_history.to_string() + " reads " + std::to_string(o.train.readout_history.future()) +
                " future frames, so the model tracks recorded sequences only: set [tracker] mode = offline "
                "(share/configs/temporal_offline.ini does), or use causal offsets (<= 0) for online tracking.");
  }
  return o;
}

std::vector<SectionSpec> config_sections(const Config& config, const PluginRegistry& registry) {
  std::vector<SectionSpec> sections = engine_sections();
  for (const std::string& name : method_names()) {
    const MethodEntry& method = find_method(name);
    if (method.sections) method.sections(config, registry, sections);
  }
  return sections;
}

namespace {

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) out.push_back(line);
  }
  return out;
}

// Where a plugin's constructor error points: the line of the parameter it names (quoted, or
// followed by " must" / " =", as plugins word range errors), looked up in the sections that
// feed the choice ([role.activity], [role], [plugin]); else the section header.
std::string blamed_location(const Config& config, Role role, const std::string& section, const std::string& message) {
  std::vector<std::string> feeding{section, section_name(role)};
  if (const auto plugin = config.get(section, "plugin")) feeding.push_back(plugin->value);
  else if (const auto base = config.get(section_name(role), "plugin")) feeding.push_back(base->value);
  for (const auto& s : feeding) {
    for (const auto& [key, entry] : config.section(s)) {
      if (key == "plugin") continue;
      if (message.find("'" + key + "'") != std::string::npos || message.find(" " + key + " must") != std::string::npos ||
          message.find(": " + key + " must") != std::string::npos || message.find(" " + key + " =") != std::string::npos) {
        return location(entry);
      }
    }
  }
  return config.section_location(section);
}

// Where an engine section's own check points: the line of the key its message names first (as a
// whole word: "frame_step" is not found in "readout_frame_step"), else the section header, else
// the config.
std::string key_location(const Config& config, const std::string& section, const std::string& message) {
  auto word_char = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; };
  std::size_t first = std::string::npos;
  std::string where;
  for (const auto& [key, entry] : config.section(section)) {
    for (std::size_t at = message.find(key); at != std::string::npos; at = message.find(key, at + 1)) {
      const bool starts = at == 0 || !word_char(message[at - 1]);
      const bool ends = at + key.size() == message.size() || !word_char(message[at + key.size()]);
      if (starts && ends) {
        if (at < first) {
          first = at;
          where = location(entry);
        }
        break;
      }
    }
  }
  if (!where.empty()) return where;
  if (config.has_section(section)) return config.section_location(section);
  return config.source().empty() ? std::string("configuration") : config.source();
}

// The checks of an engine section that a key's own type and range cannot make (keys that must go
// together, a list's form), as problems at the key they name.
template <class Options>
void check_engine_section(const Config& config, const SectionSpec& spec, std::vector<std::string>& problems) {
  try {
    Options::from(section_values(config, spec));
  } catch (const Error& e) {
    problems.push_back(key_location(config, spec.name, e.what()) + ": " + e.what());
  }
}

// The problems of one config, each line as validate() words it.
std::vector<std::string> config_problems(const Config& config, const std::string& given_method,
                                         const PluginRegistry& registry) {
  std::vector<std::string> problems;
  std::string method = given_method;
  try {
    if (method.empty()) method = model_method(config);
    find_method(method);
  } catch (const Error& e) {
    for (auto& l : lines_of(e.what())) problems.push_back(l);
  }
  const bool compound = method == "compound" || method == "global_manifold";
  try {
    validate(config, registry, config_sections(config, registry), {},
             compound ? compound_roles() : std::vector<Role>{});
  } catch (const Error& e) {
    for (auto& l : lines_of(e.what())) problems.push_back(l);
  }
  if (!problems.empty()) return problems;
  // Every key is known and typed: the engine sections' own checks ([train] and [tracker] are read
  // by the compound methods only, [data] by every method)...
  check_engine_section<DataOptions>(config, data_section(), problems);
  if (compound) {
    check_engine_section<TrainOptions>(config, train_section(), problems);
    check_engine_section<TrackerOptions>(config, tracker_section(), problems);
  }
  // ... then let each chosen plugin check its values (ranges,
  // combinations) by constructing it, which is cheap and reads no data.
  for (Role role : all_roles()) {
    const std::string base = section_name(role);
    std::vector<std::pair<std::string, std::string>> sections;  // section, activity
    if (config.get(base, "plugin")) sections.emplace_back(base, "");
    for (const auto& section : config.sections()) {
      if (section.rfind(base + ".", 0) == 0 && chooses(config, role, section.substr(base.size() + 1))) {
        sections.emplace_back(section, section.substr(base.size() + 1));
      }
    }
    for (const auto& [section, activity] : sections) {
      try {
        const ComponentChoice choice = component(config, role, activity);
        registry.create_plugin(choice.plugin, kind_of(role), choice.parameters, choice.context);
      } catch (const Error& e) {
        problems.push_back(blamed_location(config, role, section, e.what()) + ": " + e.what());
      }
    }
  }
  return problems;
}

}  // namespace

void validate_configs(const std::vector<LabelledConfig>& configs, const PluginRegistry& registry) {
  std::vector<std::string> all;
  for (const auto& c : configs) {
    for (const auto& p : config_problems(*c.config, c.method, registry)) {
      const std::string line = c.label.empty() ? p : c.label + ": " + p;
      if (std::find(all.begin(), all.end(), line) == all.end()) all.push_back(line);
    }
  }
  if (all.empty()) return;
  std::string message;
  for (const auto& l : all) message += (message.empty() ? "" : "\n") + l;
  throw Error(message);
}

}  // namespace manitrack::engine
