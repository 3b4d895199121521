// The tracker's per-frame output CSV (docs/formats.md "Tracker output"):
//
//   frame,activity,activity_id,confidence,reinitialised,sensors_observed,x.0..x.{d-1},y.<label>...,
//   <joint>.qw,<joint>.qx,<joint>.qy,<joint>.qz ...,<joint>.x,<joint>.y,<joint>.z ...
//
//  frame          the input row's frame index (or row number when the input has times)
//  activity       activity name; activity_id its index in the model's list (-1 = none)
//  confidence     share of the deciding particles (or votes) for that activity, [0, 1]
//  reinitialised  1 when the filter lost every particle and restarted from the priors
//  sensors_observed  how many sensors had a complete value in the input row (0 = the estimate
//                 is the dynamics' prediction only; see ObservationGate for its confidence)
//  x.i            latent coordinates on the chosen manifold; empty cells past its d_x and for
//                 methods without a latent space
//  y.<label>      the pose vector (BodyModel encoding: rotation vectors relative to the
//                 per-joint reference, radians; pelvis tilt 2 numbers)
//  <joint>.q*     local joint rotations decoded from y, unit quaternions (w >= 0); the pelvis
//                 row is its heading-free global rotation
//  <joint>.x/y/z  joint positions in mm by forward kinematics of the training skeleton,
//                 pelvis at the origin, heading removed, BVH world axes (+Y up)
// The rotation and position columns are present only when the model carries a body model.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/data/pose.hpp"
#include "manitrack/data/sensors.hpp"
#include "manitrack/engine/estimator.hpp"

namespace manitrack::engine {

// Honest uncertainty for missing data. Counts the sensors observed in a frame (every component
// finite) and, on a frame where none is, replaces the estimator's confidence, which only says
// how the particles agree, by one that says how old the evidence is: the confidence of the last
// frame with an observation, halved every `half_life_frames` frames without one (0 before the
// first observation: a sequence without any data is never classified with confidence).
class ObservationGate {
 public:
  ObservationGate(data::Observation kind, Eigen::Index sensor_dim, double half_life_frames = 15.0);
  // Returns the number of sensors observed in `s` and adjusts `estimate.confidence`.
  int apply(const Eigen::Ref<const Eigen::VectorXd>& s, FrameEstimate& estimate);
  long long frames_with_data() const { return frames_with_data_; }
  void reset();

 private:
  int width_;
  Eigen::Index sensors_;
  double half_life_;
  double last_confidence_ = 0.0;
  long long unobserved_run_ = 0;
  long long frames_with_data_ = 0;
};

class EstimateCsv {
 public:
  EstimateCsv(std::vector<std::string> activities, Eigen::Index latent_dim, Eigen::Index pose_dim,
              std::shared_ptr<const data::BodyModel> body);
  std::string header() const;  // with trailing newline
  // Appends one line (with newline) for `estimate` to `out`.
  // `sensors_observed`: ObservationGate::apply's count for this frame.
  void append(std::string& out, long long frame, int sensors_observed, const FrameEstimate& estimate) const;

 private:
  std::vector<std::string> activities_;
  Eigen::Index latent_dim_, pose_dim_;
  std::shared_ptr<const data::BodyModel> body_;
};

}  // namespace manitrack::engine
