// Online self-calibration of a sensor stream: an estimate of each column's mounting offset from
// the residual between the raw observation and a reference (what a calibrated sensor would read
// there, as the model or lookup sees it), kept as an exponentially forgetting mean
//
//   b_j,t = Σ_k λ^(t-k) r_j,k / (Σ_k λ^(t-k) + P),  r_j,k = clamp(s_j,k - ŝ_j,k, ±clip),
//   λ = 2^(-1/halflife),  P = prior pseudo-frames of zero offset,
//
// and removed from the next frame before anything sees it (apply). Causal: the offset of frame t
// uses frames before t only. Shared by the compound tracker ([tracker] self_calibration) and the
// temporal lookup baseline ([temporal_lookup] self_calibration), so both calibrate the same way
// (docs/method.md "Online self-calibration").
#pragma once

#include <Eigen/Core>

namespace manitrack::data {

struct SelfCalibrationOptions {
  double halflife = 34;  // frames: the forgetting mean halves a residual's weight in this many frames
  double prior = 20;     // pseudo-frames of zero offset (shrinks the estimate while little is seen)
  double clip = 20;      // a frame's residual is clipped to +-clip (observation units)
};

class SelfCalibration {
 public:
  SelfCalibration() = default;
  // Throws manitrack::Error unless halflife > 0, prior >= 0 and clip > 0 (all finite).
  SelfCalibration(Eigen::Index columns, SelfCalibrationOptions options);

  // Forgets every residual (the offsets are zero again).
  void reset();
  // out = s - offsets(), per column; a missing value (NaN) stays missing. out may alias s.
  void apply(const Eigen::Ref<const Eigen::VectorXd>& s, Eigen::Ref<Eigen::VectorXd> out) const;
  // Every observed (finite) column's residual s_j - reference_j enters the mean; other columns
  // keep their sums (a missing value says nothing). A non-finite reference value is skipped too.
  void update(const Eigen::Ref<const Eigen::VectorXd>& s, const Eigen::Ref<const Eigen::VectorXd>& reference);
  // The current offsets b (zeros before any frame when prior = 0, not 0/0).
  Eigen::VectorXd offsets() const;
  // The same into out (columns() entries), without allocating: for per-frame use.
  void offsets(Eigen::Ref<Eigen::VectorXd> out) const;

  Eigen::Index columns() const { return sum_.size(); }
  const SelfCalibrationOptions& options() const { return options_; }

 private:
  SelfCalibrationOptions options_;
  double decay_ = 1;
  Eigen::VectorXd sum_, weight_;  // forgetting sums of the residuals and of their weights
};

}  // namespace manitrack::data
