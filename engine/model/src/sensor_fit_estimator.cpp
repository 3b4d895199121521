#include "manitrack/engine/sensor_fit_estimator.hpp"

#include <cmath>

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
  residual_sum_ = Eigen::VectorXd::Zero(sensors_.sensors());
  residual_weight_ = Eigen::VectorXd::Zero(sensors_.sensors());
  decay_ = std::exp2(-1.0 / options_.self_calibration_halflife);
}

Eigen::VectorXd SensorFitEstimator::sensor_offsets() const {
  return options_.self_calibration ? calibration_.offsets() : Eigen::VectorXd::Zero(method_->sensor_dim());
}

void SensorFitEstimator::reset(std::uint64_t seed) {
  method_->reset(seed);
  calibration_.reset();
  residual_sum_.setZero();
  residual_weight_.setZero();
}

void SensorFitEstimator::fit(const Eigen::Ref<const Eigen::VectorXd>& s, FrameEstimate& out) {
  if (out.pose.size() != sensors_.body().pose_dim()) return;  // nothing estimated (no pose)
  if (options_.self_calibration) calibration_.apply(s, calibrated_);
  else calibrated_ = s;
  // h(ŷ): the reading of the method's own estimate, before it is fitted (a residual measured
  // after the fit would shrink toward zero and hide the offset). Angles are taken on the circle
  // (a roll of 179 against -179 is 2 degrees, not 358).
  predicted_ = sensors_.observe(out.pose);
  const bool angles = sensors_.observation() == data::Observation::PitchRoll;
  for (Eigen::Index j = 0; j < s.size(); ++j)
    if (angles && std::isfinite(s(j))) predicted_(j) = s(j) - std::remainder(s(j) - predicted_(j), 360.0);
  if (options_.gain == SensorFitOptions::Gain::Adaptive) {
    // Wiener gain per sensor from the residual angles of this frame and the past.
    const Eigen::VectorXd theta = sensors_.residual_angles(calibrated_, out.pose);
    const double noise = 2 * std::pow(options_.sensor_noise * M_PI / 180, 2);
    for (int i = 0; i < sensors_.sensors(); ++i) {
      residual_sum_(i) *= decay_;
      residual_weight_(i) *= decay_;
      if (std::isfinite(theta(i))) {
        residual_sum_(i) += theta(i) * theta(i);
        residual_weight_(i) += 1;
      }
      // The calibration's prior pseudo-frames enter at the noise level: no gain until the residuals
      // show more than noise.
      const double prior = options_.self_calibration_prior;
      const double mean = residual_weight_(i) + prior > 0
                              ? (residual_sum_(i) + prior * noise) / (residual_weight_(i) + prior) : 0;
      fractions_(i) = mean > noise ? std::min(options_.fraction, 1 - noise / mean) : 0;
    }
  }
  sensors_.fit(calibrated_, fractions_, out.pose);
  if (options_.self_calibration) calibration_.update(s, predicted_);
}

void SensorFitEstimator::step(const Eigen::Ref<const Eigen::VectorXd>& s, FrameEstimate& out) {
  method_->step(s, out);
  fit(s, out);
}

void SensorFitEstimator::estimate_sequence(const Eigen::Ref<const Eigen::MatrixXd>& sensors, std::uint64_t seed,
                                           std::vector<FrameEstimate>& out) {
  method_->estimate_sequence(sensors, seed, out);
  calibration_.reset();
  residual_sum_.setZero();
  residual_weight_.setZero();
  for (Eigen::Index t = 0; t < sensors.rows(); ++t) fit(sensors.row(t).transpose(), out[t]);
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
