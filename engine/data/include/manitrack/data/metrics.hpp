// Pose errors, exactly as docs/method.md "Metrics" defines them; per-frame values (the caller averages
// over frames, activities or sequences).
//
// e_ang (degrees): per joint of the BodyModel's joint set (all K joints, the pelvis
//   included: its heading-free tilt), the geodesic angle between the estimated and the
//   true local rotation; averaged over the K joints.
// e_dist (mm): per joint of the joint set EXCEPT the pelvis (K - 1 joints: the pelvis is
//   at the origin in both), the Euclidean distance between estimated and true FK
//   positions, root at origin and heading removed on both sides (equivalently: the
//   estimated heading set to the true heading); averaged over the K - 1 joints.
// NaN rows in the estimate give NaN for that frame.
#pragma once

#include <Eigen/Core>

#include "manitrack/data/pose.hpp"

namespace manitrack::data {

// y_est, y_true: N x d_y. Returns N per-frame e_ang values in degrees.
Eigen::VectorXd angular_error_deg(const BodyModel& body, const Eigen::Ref<const Eigen::MatrixXd>& y_est,
                                  const Eigen::Ref<const Eigen::MatrixXd>& y_true);

// Positions N x 3K (BodyModel::decode_positions / Recording::joint_positions). Returns N
// per-frame e_dist values in mm.
Eigen::VectorXd position_error_mm(const BodyModel& body, const Eigen::Ref<const Eigen::MatrixXd>& positions_est,
                                  const Eigen::Ref<const Eigen::MatrixXd>& positions_true);

// Convenience: decodes y_est and compares with true positions.
Eigen::VectorXd position_error_mm_from_pose(const BodyModel& body, const Eigen::Ref<const Eigen::MatrixXd>& y_est,
                                            const Eigen::Ref<const Eigen::MatrixXd>& positions_true);

}  // namespace manitrack::data
