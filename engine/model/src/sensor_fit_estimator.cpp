#include "manitrack/engine/sensor_fit_estimator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "manitrack/sdk/error.hpp"

namespace manitrack::engine {

SensorFitEstimator::SensorFitEstimator(std::unique_ptr<Estimator> method, data::SensorPoseModel sensors,
                                       SensorFitOptions options)
    : method_(std::move(method)), sensors_(std::move(sensors)), options_(options) {
  if (!method_) throw Error("SensorFitEstimator: no method to wrap");
  if (sensors_.sensor_dim() != method_->sensor_dim())
    throw Error("[sensor_fit]: the sensor set gives " + std::to_string(sensors_.sensor_dim()) +
                " observation columns, the method reads " + std::to_string(method_->sensor_dim()));
  if (sensors_.body().pose_dim() != method_->pose_dim())
    throw Error("[sensor_fit]: the body model's poses have " + std::to_string(sensors_.body().pose_dim()) +
                " values, the method's " + std::to_string(method_->pose_dim()));
  data::SelfCalibrationOptions c;
  c.halflife = options_.self_calibration_halflife;
  c.prior = options_.self_calibration_prior;
  c.clip = options_.self_calibration_clip;
  calibration_ = data::SelfCalibration(method_->sensor_dim(), c);
  calibrated_.resize(method_->sensor_dim());
  fractions_ = Eigen::VectorXd::Constant(sensors_.sensors(), options_.fraction);
  // E[θ²] is the same forgetting mean as the offsets, over θ² - 2σ² (its prior pseudo-frames at the
  // noise level); θ² <= π², so nothing is clipped.
  c.clip = M_PI * M_PI;
  excess_power_ = data::SelfCalibration(sensors_.sensors(), c);
  noise_power_ = Eigen::VectorXd::Constant(sensors_.sensors(), 2 * std::pow(options_.sensor_noise * M_PI / 180, 2));
}

Eigen::VectorXd SensorFitEstimator::sensor_offsets() const {
  return options_.self_calibration ? calibration_.offsets() : Eigen::VectorXd::Zero(method_->sensor_dim());
}

void SensorFitEstimator::reset(std::uint64_t seed) {
  method_->reset(seed);
  calibration_.reset();
  excess_power_.reset();
}

void SensorFitEstimator::fit(const Eigen::Ref<const Eigen::VectorXd>& s, FrameEstimate& out) {
  if (out.pose.size() != sensors_.body().pose_dim()) return;  // nothing estimated (no pose)
  if (options_.self_calibration) calibration_.apply(s, calibrated_);
  else calibrated_ = s;
  // h(ŷ): the reading of the method's own estimate, before it is fitted (a residual measured
  // after the fit would shrink toward zero and hide the offset).
  if (options_.self_calibration) {
    predicted_ = sensors_.observe(out.pose);
    for (Eigen::Index j = 0; j < s.size(); ++j)
      if (std::isfinite(s(j))) predicted_(j) = s(j) - residual(s(j), predicted_(j));
  }
  if (options_.gain == SensorFitOptions::Gain::Adaptive) {
    // Wiener gain per sensor from the residual angles of this frame and the past.
    const Eigen::VectorXd theta = sensors_.residual_angles(calibrated_, out.pose);
    excess_power_.update(theta.array().square().matrix(), noise_power_);
    const Eigen::VectorXd power = excess_power_.offsets() + noise_power_;
    for (int i = 0; i < sensors_.sensors(); ++i)
      fractions_(i) = gain(power(i), noise_power_(i));
  }
  sensors_.fit(calibrated_, fractions_, out.pose);
  if (options_.self_calibration) calibration_.update(s, predicted_);
}

double SensorFitEstimator::residual(double s, double h) const {
  return sensors_.observation() == data::Observation::PitchRoll ? std::remainder(s - h, 360.0) : s - h;
}

double SensorFitEstimator::gain(double power, double noise) const {
  return power > noise ? std::min(options_.fraction, 1 - noise / power) : 0;
}

void SensorFitEstimator::step(const Eigen::Ref<const Eigen::VectorXd>& s, FrameEstimate& out) {
  method_->step(s, out);
  fit(s, out);
}

void SensorFitEstimator::estimate_sequence(const Eigen::Ref<const Eigen::MatrixXd>& sensors, std::uint64_t seed,
                                           std::vector<FrameEstimate>& out) {
  method_->estimate_sequence(sensors, seed, out);
  calibration_.reset();
  excess_power_.reset();
  if (method_->causal() || options_.offline_pass == SensorFitOptions::OfflinePass::Forward) {
    // A causal method's sequence is its online estimates, and so is their fit.
    for (Eigen::Index t = 0; t < sensors.rows(); ++t) fit(sensors.row(t).transpose(), out[t]);
    return;
  }
  fit_two_sided(sensors, out);
}

namespace {

// Σ_k λ^|t-k| v_k over the frames with a finite v_k (and the matching weights Σ λ^|t-k|), per
// column: a forward and a backward forgetting sum, frame t counted once.
void two_sided_sums(const Eigen::MatrixXd& v, double lambda, Eigen::MatrixXd& sum, Eigen::MatrixXd& weight) {
  const Eigen::Index T = v.rows(), C = v.cols();
  Eigen::MatrixXd fs = Eigen::MatrixXd::Zero(T, C), fw = fs, bs = fs, bw = fs;
  for (Eigen::Index j = 0; j < C; ++j) {
    double s = 0, w = 0;
    for (Eigen::Index t = 0; t < T; ++t) {
      s *= lambda;
      w *= lambda;
      if (std::isfinite(v(t, j))) s += v(t, j), w += 1;
      fs(t, j) = s, fw(t, j) = w;
    }
    s = 0, w = 0;
    for (Eigen::Index t = T - 1; t >= 0; --t) {
      s *= lambda;
      w *= lambda;
      if (std::isfinite(v(t, j))) s += v(t, j), w += 1;
      bs(t, j) = s, bw(t, j) = w;
    }
  }
  const Eigen::MatrixXd own = v.unaryExpr([](double x) { return std::isfinite(x) ? x : 0.0; });
  const Eigen::MatrixXd seen = v.unaryExpr([](double x) { return std::isfinite(x) ? 1.0 : 0.0; });
  sum = fs + bs - own;
  weight = fw + bw - seen;
}

}  // namespace

void SensorFitEstimator::fit_two_sided(const Eigen::Ref<const Eigen::MatrixXd>& sensors,
                                       std::vector<FrameEstimate>& out) {
  const Eigen::Index T = sensors.rows(), C = sensors.cols();
  const double decay = std::exp2(-1.0 / options_.self_calibration_halflife);
  // Residuals to the method's estimates, clipped as the forgetting mean clips them.
  Eigen::MatrixXd r = Eigen::MatrixXd::Constant(T, C, std::numeric_limits<double>::quiet_NaN());
  for (Eigen::Index t = 0; t < T; ++t) {
    if (out[t].pose.size() != sensors_.body().pose_dim()) continue;
    const Eigen::VectorXd h = sensors_.observe(out[t].pose);
    for (Eigen::Index j = 0; j < C; ++j) {
      const double s = sensors(t, j);
      if (!std::isfinite(s)) continue;
      r(t, j) = std::clamp(residual(s, h(j)), -options_.self_calibration_clip, options_.self_calibration_clip);
    }
  }
  Eigen::MatrixXd offsets = Eigen::MatrixXd::Zero(T, C);
  if (options_.self_calibration) {
    Eigen::MatrixXd sum, weight;
    two_sided_sums(r, decay, sum, weight);
    offsets = sum.array() / (weight.array() + options_.self_calibration_prior);
  }
  Eigen::MatrixXd calibrated = sensors - offsets;  // NaN stays NaN
  // The adaptive gain's E[θ²], two-sided as well, its prior at the noise level.
  const double noise = noise_power_(0);
  Eigen::MatrixXd gains = Eigen::MatrixXd::Constant(T, sensors_.sensors(), options_.fraction);
  if (options_.gain == SensorFitOptions::Gain::Adaptive) {
    Eigen::MatrixXd theta2 = Eigen::MatrixXd::Constant(T, sensors_.sensors(), std::numeric_limits<double>::quiet_NaN());
    for (Eigen::Index t = 0; t < T; ++t) {
      if (out[t].pose.size() != sensors_.body().pose_dim()) continue;
      theta2.row(t) = sensors_.residual_angles(calibrated.row(t).transpose(), out[t].pose).array().square().transpose();
    }
    Eigen::MatrixXd sum, weight;
    two_sided_sums(theta2, decay, sum, weight);
    const double prior = options_.self_calibration_prior;
    for (Eigen::Index t = 0; t < T; ++t)
      for (int i = 0; i < sensors_.sensors(); ++i)
        gains(t, i) = gain((sum(t, i) + prior * noise) / (weight(t, i) + prior), noise);
  }
  for (Eigen::Index t = 0; t < T; ++t)
    if (out[t].pose.size() == sensors_.body().pose_dim())
      sensors_.fit(calibrated.row(t).transpose(), gains.row(t).transpose(), out[t].pose);
}

std::unique_ptr<Estimator> with_sensor_fit(std::unique_ptr<Estimator> method, const SensorFitOptions& options,
                                           std::shared_ptr<const data::BodyModel> body,
                                           const std::vector<data::SensorSpec>& sensors,
                                           data::Observation observation) {
  if (!options.enabled()) return method;
  if (!body)
    throw Error("[sensor_fit] fraction = " + std::to_string(options.fraction) +
                ": fitting poses to the sensors needs the body model, and this model has none");
  try {
    const data::SensorModel model(*body, sensors);
    return std::make_unique<SensorFitEstimator>(std::move(method),
                                                data::SensorPoseModel(std::move(body), model, observation), options);
  } catch (const Error& e) {
    throw Error(std::string("[sensor_fit]: ") + e.what());
  }
}

}  // namespace manitrack::engine
