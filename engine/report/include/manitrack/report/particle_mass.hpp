// The switching particle filter's posterior mass per activity, frame by frame: the share of
// the normalised particle weight on each activity's manifold after the frame's update (the
// filter resamples at the start of the next frame). Written by `manitrack-track --mass FILE`
// as CSV `frame,<activity>,...` (4 decimals, rows sum to 1) and shown by the report.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/engine/estimator.hpp"

namespace manitrack::report {

class ParticleMassRecorder {
 public:
  // Throws for a method without one manifold per activity (baselines, global_manifold):
  // call it before tracking.
  explicit ParticleMassRecorder(const engine::Estimator& estimator);
  // After estimator.step() of the frame with index column value `frame`.
  void add(long long frame);
  std::string csv() const;

 private:
  const engine::Estimator& estimator_;
  std::string text_;
};

}  // namespace manitrack::report
