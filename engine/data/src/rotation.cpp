#include "manitrack/data/rotation.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/SVD>

namespace manitrack::data {

Eigen::Quaterniond axis_rotation(int axis, double angle_rad) {
  const double h = 0.5 * angle_rad;
  Eigen::Quaterniond q(std::cos(h), 0, 0, 0);
  q.coeffs()[axis] = std::sin(h);  // coeffs() is (x, y, z, w)
  return q;
}

Eigen::Quaterniond euler_intrinsic_deg(const int axes[3], const double angles_deg[3]) {
  constexpr double kDeg = M_PI / 180.0;
  return axis_rotation(axes[0], angles_deg[0] * kDeg) * axis_rotation(axes[1], angles_deg[1] * kDeg) *
         axis_rotation(axes[2], angles_deg[2] * kDeg);
}

void euler_intrinsic_from_quat(const Eigen::Quaterniond& q, const int axes[3], double angles_deg[3]) {
  // R = R_i(a) R_j(b) R_k(c); s = +1 for the cyclic orders (XYZ, YZX, ZXY), -1 otherwise.
  // Then R[i][k] = s sin b, (R[j][k], R[k][k]) = cos b (-s sin a, cos a) and
  // (R[i][j], R[i][i]) = cos b (-s sin c, cos c).
  const int i = axes[0], j = axes[1], k = axes[2];
  const double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  const Eigen::Matrix3d R = q.normalized().toRotationMatrix();
  constexpr double kDeg = 180.0 / M_PI;
  const double cos_b = std::hypot(R(i, i), R(i, j));
  double a, b, c;
  b = std::atan2(s * R(i, k), cos_b);
  if (cos_b > 1e-9) {
    a = std::atan2(-s * R(j, k), R(k, k));
    c = std::atan2(-s * R(i, j), R(i, i));
  } else {
    // Gimbal lock: only a + c (or a - c) is defined; with c = 0, column j of R is R_i(a) e_j.
    c = 0.0;
    a = std::atan2(s * R(k, j), R(j, j));
  }
  angles_deg[0] = a * kDeg;
  angles_deg[1] = b * kDeg;
  angles_deg[2] = c * kDeg;
}

Eigen::Quaterniond rotvec_exp(const Eigen::Vector3d& v) {
  const double angle = v.norm();
  if (angle < 1e-12) {
    // Second-order accurate near zero; normalised below.
    Eigen::Quaterniond q(1.0, 0.5 * v.x(), 0.5 * v.y(), 0.5 * v.z());
    return q.normalized();
  }
  const Eigen::Vector3d axis = v / angle;
  const double s = std::sin(0.5 * angle);
  return Eigen::Quaterniond(std::cos(0.5 * angle), s * axis.x(), s * axis.y(), s * axis.z());
}

Eigen::Vector3d rotvec_log(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in;
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d v = q.vec();
  const double s = v.norm();
  if (s < 1e-12) return 2.0 * v / std::max(q.w(), 1e-300);
  const double angle = 2.0 * std::atan2(s, q.w());
  return v * (angle / s);
}

double geodesic_angle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  // atan2 form: accurate for small angles too (acos of a dot product is not).
  const Eigen::Quaterniond d = a.conjugate() * b;
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

Eigen::Quaterniond slerp_short(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b, double t) {
  // Eigen's slerp already takes the shorter arc.
  return a.slerp(t, b).normalized();
}

Eigen::Quaterniond heading_twist(const Eigen::Quaterniond& q) {
  // Twist about +Y of a decomposition q = twist * swing: the (w, y) part of q, normalised
  // (the same projection gives the twist for either order of the factors).
  const double n = std::hypot(q.w(), q.y());
  if (n < 1e-12) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(q.w() / n, 0.0, q.y() / n, 0.0);
}

Eigen::Quaterniond chordal_mean(const Eigen::Ref<const Eigen::MatrixXd>& quats) {
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (Eigen::Index i = 0; i < quats.rows(); ++i) {
    Eigen::Quaterniond q(quats(i, 0), quats(i, 1), quats(i, 2), quats(i, 3));
    sum += q.normalized().toRotationMatrix();
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Eigen::Matrix3d r = svd.matrixU() * d * svd.matrixV().transpose();
  Eigen::Quaterniond out(r);
  if (out.w() < 0) out.coeffs() = -out.coeffs();
  return out.normalized();
}

}  // namespace manitrack::data
