// The analytic sensor model h(y): what the orientation sensors read for a pose vector y, from the
// body's forward kinematics and the sensors' mountings (sensors.hpp), and a pose moved toward a
// reading. Every estimator reads poses out of training data (a lookup, a regression, a manifold);
// none of them can return a pose the training data do not hold, however clearly the sensors show
// it. The sensors' own physics can: a sensor fixes the gravity direction in its segment's frame,
// i.e. the segment's rotation up to a turn about the vertical, so a pose whose segments point
// where the sensors say can be reached from any estimate by rotating each sensed segment.
//
// fit(s, fraction, y): for each sensor, parents before children (an upper arm before its
// forearm), the smallest rotation of its segment that makes it read s (the rotation about the
// axis perpendicular to the predicted and the observed up directions), scaled by `fraction`
// (0: y unchanged, 1: the sensor reads s exactly) and applied to the segment's local rotation in
// y; the segment's children keep their local rotations and so turn with it. A missing value (NaN)
// leaves that sensor's segment as it is. What a sensor cannot see (its segment's turn about the
// vertical, every unsensed joint) stays the estimator's.
//
// The body must be the one the sensors were synthesised (or calibrated) with: the mountings are
// defined on its reference pose. h(encode(motion)) reproduces the clean sensors of that motion.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "manitrack/data/pose.hpp"
#include "manitrack/data/sensors.hpp"

namespace manitrack::data {

class SensorPoseModel {
 public:
  // Throws manitrack::Error naming the sensor when its segment is not in the body's pose joint
  // set (its rotation could not be corrected) or the body has no skeleton.
  SensorPoseModel(std::shared_ptr<const BodyModel> body, const SensorModel& sensors, Observation kind);

  const BodyModel& body() const { return *body_; }
  Observation observation() const { return kind_; }
  Eigen::Index sensor_dim() const { return static_cast<Eigen::Index>(mounting_.size()) * observation_width(kind_); }

  // h(y): the clean reading of every sensor for pose y (d_y), observation order and units.
  Eigen::VectorXd observe(const Eigen::Ref<const Eigen::VectorXd>& y) const;
  int sensors() const { return static_cast<int>(mounting_.size()); }
  // Moves y toward the reading s (see above). fraction in [0, 1]; throws otherwise.
  void fit(const Eigen::Ref<const Eigen::VectorXd>& s, double fraction, Eigen::Ref<Eigen::VectorXd> y) const;
  // The same with one fraction per sensor (sensors() entries, each in [0, 1]).
  void fit(const Eigen::Ref<const Eigen::VectorXd>& s, const Eigen::Ref<const Eigen::VectorXd>& fractions,
           Eigen::Ref<Eigen::VectorXd> y) const;
  // Per sensor, the angle (radians) between the up direction it would read for pose y and the one
  // it reads in s: how far the fit would turn that segment at fraction 1 (NaN when missing).
  Eigen::VectorXd residual_angles(const Eigen::Ref<const Eigen::VectorXd>& s,
                                  const Eigen::Ref<const Eigen::VectorXd>& y) const;

 private:
  std::shared_ptr<const BodyModel> body_;
  Observation kind_;
  std::vector<int> order_;             // pelvis subtree, parents first (skeleton indices)
  std::vector<int> slot_;              // skeleton joint -> index in the joint set, -1 = outside
  std::vector<int> sensor_order_;      // sensors sorted by their segment's position in order_
  std::vector<int> segment_;           // per sensor: skeleton index of its segment
  std::vector<std::vector<int>> subtree_;  // per sensor: its segment and the joints below, parents first
  std::vector<Eigen::Quaterniond> mounting_;  // per sensor: sensor -> segment
  std::vector<Eigen::Quaterniond> reference_;  // per skeleton joint: local reference rotation

  // Global rotations (heading-free) of every joint of the subtree for pose y.
  void globals(const Eigen::Ref<const Eigen::VectorXd>& y, std::vector<Eigen::Quaterniond>& g) const;
  // g[j] from its parent's (already current) global rotation and j's local rotation in y.
  void update_global(const Eigen::Ref<const Eigen::VectorXd>& y, int j, std::vector<Eigen::Quaterniond>& g) const;
  // Up direction (sensor coordinates) read by sensor i from observation s; false when missing.
  bool observed_up(const Eigen::Ref<const Eigen::VectorXd>& s, int i, Eigen::Vector3d& up) const;
};

}  // namespace manitrack::data
