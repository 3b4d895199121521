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
  const Eigen::ArrayXd w = weight_.array() + options_.prior;
  return (w > 0).select(sum_.array() / w, 0.0).matrix();
}

Eigen::MatrixXd SelfCalibration::smoothed_offsets(const Eigen::Ref<const Eigen::MatrixXd>& residuals,
                                                  const SelfCalibrationOptions& options) {
  const SelfCalibration check(residuals.cols(), options);  // validates the options
  const double decay = check.decay_, clip = options.clip;
  const Eigen::Index n = residuals.rows();
  Eigen::MatrixXd out(n, residuals.cols());
  Eigen::VectorXd sum(n), weight(n);
  for (Eigen::Index j = 0; j < residuals.cols(); ++j) {
    // Forward sums (frames <= t), then the backward ones (frames > t) added on the way back. As
    // online, a frame where the column is missing neither adds nor ages (and gets the offset of
    // its neighbours).
    double s = 0, w = 0;
    for (Eigen::Index t = 0; t < n; ++t) {
      const double r = residuals(t, j);
      if (std::isfinite(r)) {
        s = decay * s + std::clamp(r, -clip, clip);
        w = decay * w + 1;
      }
      sum[t] = s;
      weight[t] = w;
    }
    s = w = 0;
    for (Eigen::Index t = n - 1; t >= 0; --t) {
      const double total = weight[t] + w + options.prior;
      out(t, j) = total > 0 ? (sum[t] + s) / total : 0.0;
      const double r = residuals(t, j);
      if (std::isfinite(r)) {
        s = decay * (s + std::clamp(r, -clip, clip));
        w = decay * (w + 1);
      }
    }
  }
  return out;
}

}  // namespace manitrack::data
