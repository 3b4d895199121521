#include "manitrack/data/self_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "manitrack/sdk/error.hpp"

namespace manitrack::data {

SelfCalibration::SelfCalibration(Eigen::Index columns, SelfCalibrationOptions options) : options_(options) {
  if (!(options.halflife > 0) || !std::isfinite(options.halflife))
    throw Error("self-calibration: half-life " + std::to_string(options.halflife) + ": expected a positive number of frames");
  if (!(options.prior >= 0) || !std::isfinite(options.prior))
    throw Error("self-calibration: prior " + std::to_string(options.prior) + ": expected pseudo-frames >= 0");
  if (!(options.clip > 0) || !std::isfinite(options.clip))
    throw Error("self-calibration: clip " + std::to_string(options.clip) + ": expected a positive bound");
  decay_ = std::exp2(-1.0 / options.halflife);
  sum_.setZero(columns);
  weight_.setZero(columns);
}

void SelfCalibration::reset() {
  sum_.setZero();
  weight_.setZero();
}

void SelfCalibration::apply(const Eigen::Ref<const Eigen::VectorXd>& s, Eigen::Ref<Eigen::VectorXd> out) const {
  for (Eigen::Index j = 0; j < sum_.size(); ++j) {
    const double w = weight_[j] + options_.prior;
    out[j] = w > 0 ? s[j] - sum_[j] / w : s[j];
  }
}

void SelfCalibration::update(const Eigen::Ref<const Eigen::VectorXd>& s,
                             const Eigen::Ref<const Eigen::VectorXd>& reference) {
  const double clip = options_.clip;
  for (Eigen::Index j = 0; j < sum_.size(); ++j) {
    if (!std::isfinite(s[j]) || !std::isfinite(reference[j])) continue;
    const double r = std::clamp(s[j] - reference[j], -clip, clip);
    sum_[j] = decay_ * sum_[j] + r;
    weight_[j] = decay_ * weight_[j] + 1;
  }
}

Eigen::VectorXd SelfCalibration::offsets() const {
  Eigen::VectorXd b(sum_.size());
  offsets(b);
  return b;
}

void SelfCalibration::offsets(Eigen::Ref<Eigen::VectorXd> out) const {
  for (Eigen::Index j = 0; j < sum_.size(); ++j) {
    const double w = weight_[j] + options_.prior;
    out[j] = w > 0 ? sum_[j] / w : 0.0;
  }
}

}  // namespace manitrack::data
