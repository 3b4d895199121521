// Rotation helpers shared by the kinematics, the pose encoding and the virtual sensors.
//
// Conventions (used everywhere in manitrack::data):
//  * A rotation acts on column vectors: v_world = R * v_local.
//  * Quaternions in matrices are stored as 4 consecutive columns (w, x, y, z), one row
//    per frame; unit norm, sign not normalised unless a function says so.
//  * Rotation vectors (axis * angle, radians) are the log map; exp/log are the usual
//    Rodrigues maps, log returns angles in [0, pi].
//  * "Up" is +Y (both BVH sources are Y-up).
#pragma once

#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace manitrack::data {

// Axis index 0/1/2 = X/Y/Z.
Eigen::Quaterniond axis_rotation(int axis, double angle_rad);

// Intrinsic Euler rotation: R = R_{axes[0]}(a0) * R_{axes[1]}(a1) * R_{axes[2]}(a2), the
// BVH convention where the CHANNELS line lists the axes left to right. Angles in degrees.
Eigen::Quaterniond euler_intrinsic_deg(const int axes[3], const double angles_deg[3]);
// Its inverse for three distinct axes (the Tait-Bryan orders BVH files use): angles in
// degrees, the middle one in [-90, 90], the outer ones in (-180, 180]. At the gimbal lock
// (middle angle +-90) the last angle is set to 0 and the first carries the combined turn.
void euler_intrinsic_from_quat(const Eigen::Quaterniond& q, const int axes[3], double angles_deg[3]);

// Rodrigues exp / log (rotation vector in radians). log picks the shorter of q and -q.
Eigen::Quaterniond rotvec_exp(const Eigen::Vector3d& v);
Eigen::Vector3d rotvec_log(const Eigen::Quaterniond& q);

// Geodesic angle between two rotations, radians in [0, pi].
double geodesic_angle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// Spherical linear interpolation along the shorter arc, t in [0, 1].
Eigen::Quaterniond slerp_short(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b, double t);

// Swing-twist about the world vertical: q = twist * swing, twist a rotation about +Y,
// swing a rotation about a horizontal axis. Returns the twist (heading). Degenerate only
// when q is a half turn about a horizontal axis (then identity is returned).
Eigen::Quaterniond heading_twist(const Eigen::Quaterniond& q);

// Chordal L2 mean of rotations (the rotation closest in Frobenius norm to the average
// rotation matrix), computed by SVD projection. `quats` is n x 4 (w, x, y, z).
Eigen::Quaterniond chordal_mean(const Eigen::Ref<const Eigen::MatrixXd>& quats);

// Read / write the quaternion in columns [4j, 4j+4) of row `row`.
inline Eigen::Quaterniond quat_at(const Eigen::MatrixXd& m, Eigen::Index row, Eigen::Index j) {
  return Eigen::Quaterniond(m(row, 4 * j), m(row, 4 * j + 1), m(row, 4 * j + 2), m(row, 4 * j + 3));
}
inline void set_quat(Eigen::MatrixXd& m, Eigen::Index row, Eigen::Index j, const Eigen::Quaterniond& q) {
  m(row, 4 * j) = q.w();
  m(row, 4 * j + 1) = q.x();
  m(row, 4 * j + 2) = q.y();
  m(row, 4 * j + 3) = q.z();
}

}  // namespace manitrack::data
