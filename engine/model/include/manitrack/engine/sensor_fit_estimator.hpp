// Any trained method with its poses fitted to the sensors ([sensor_fit], schema.hpp): the method
// estimates, then data::SensorPoseModel turns each sensed segment of its pose `fraction` of the way
// toward what the (self-calibrated) sensor reads. Activity, confidence and latent coordinates are
// the method's; only FrameEstimate::pose changes.
//
// Self-calibration (self_calibration = true): the raw reading s_t minus h(ŷ_t), the forward-
// kinematics reading of the method's own estimate, enters a forgetting mean per column
// (data::SelfCalibration) after frame t; frame t is fitted to s_t minus the offsets of frames
// before it (causal). In estimate_sequence the same pass runs forward over the method's estimates
// of the whole sequence; for an offline method, offline_pass = two_sided takes the offsets (and the
// adaptive gain's E[θ²]) from a forgetting mean over the past and the future frames instead.
//
// The wrapper owns nothing that is trained: save() writes the method's own state, and the model
// file's config text carries [sensor_fit], so with_sensor_fit() rebuilds the same wrapper when a
// model is loaded (load_estimator / take_estimator in model_file.hpp do).
#pragma once

#include <memory>

#include "manitrack/data/self_calibration.hpp"
#include "manitrack/data/sensor_fit.hpp"
#include "manitrack/engine/estimator.hpp"
#include "manitrack/engine/schema.hpp"

namespace manitrack::engine {

class SensorFitEstimator final : public Estimator {
 public:
  SensorFitEstimator(std::unique_ptr<Estimator> method, data::SensorPoseModel sensors, SensorFitOptions options);

  const SensorFitOptions& options() const { return options_; }
  // The current offset estimate (observation units, d_s); zeros when self_calibration is off.
  Eigen::VectorXd sensor_offsets() const;

  std::string method() const override { return method_->method(); }
  const std::vector<std::string>& activities() const override { return method_->activities(); }
  Eigen::Index sensor_dim() const override { return method_->sensor_dim(); }
  Eigen::Index pose_dim() const override { return method_->pose_dim(); }
  Eigen::Index latent_dim() const override { return method_->latent_dim(); }
  bool causal() const override { return method_->causal(); }
  void reset(std::uint64_t seed) override;
  void step(const Eigen::Ref<const Eigen::VectorXd>& s, FrameEstimate& out) override;
  void estimate_sequence(const Eigen::Ref<const Eigen::MatrixXd>& sensors, std::uint64_t seed,
                         std::vector<FrameEstimate>& out) override;
  RuntimeOptions runtime_options() const override { return method_->runtime_options(); }
  void set_runtime_options(const ParameterValues& values) override { method_->set_runtime_options(values); }
  void save(StateArchive& archive) const override { method_->save(archive); }
  const Estimator* wrapped() const override { return method_.get(); }

 private:
  std::unique_ptr<Estimator> method_;
  data::SensorPoseModel sensors_;
  SensorFitOptions options_;
  data::SelfCalibration calibration_;
  data::SelfCalibration excess_power_;  // gain = adaptive: per sensor the forgetting mean of θ² - 2σ²
  Eigen::VectorXd noise_power_;          // 2σ² (radians²) per sensor
  Eigen::VectorXd calibrated_, predicted_, fractions_;  // per-frame scratch

  void fit(const Eigen::Ref<const Eigen::VectorXd>& s, FrameEstimate& out);
  // s - h per column, on the circle for angles (a roll of 179 against -179 is 2 degrees, not 358).
  double residual(double s, double h) const;
  // The Wiener gain for a residual power E[θ²] against the noise 2σ², at most `fraction`.
  double gain(double power, double noise) const;
  // offline_pass = two_sided on an offline method's sequence: offsets and E[θ²] from every frame.
  void fit_two_sided(const Eigen::Ref<const Eigen::MatrixXd>& sensors, std::vector<FrameEstimate>& out);
};

// `method` wrapped when `options` is enabled (and returned as it is otherwise). The body and the
// sensor set are those the method was trained on (the training recordings' body; the model file's
// sensors). Throws manitrack::Error when fitting is asked for without a body model, or a sensor's
// segment is not in the pose joint set.
std::unique_ptr<Estimator> with_sensor_fit(std::unique_ptr<Estimator> method, const SensorFitOptions& options,
                                           std::shared_ptr<const data::BodyModel> body,
                                           const std::vector<data::SensorSpec>& sensors,
                                           data::Observation observation);

}  // namespace manitrack::engine
