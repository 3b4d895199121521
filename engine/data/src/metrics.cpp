#include "manitrack/data/metrics.hpp"

#include <cmath>

#include "manitrack/data/rotation.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::data {
namespace {

void check_same(const Eigen::Ref<const Eigen::MatrixXd>& a, const Eigen::Ref<const Eigen::MatrixXd>& b,
                Eigen::Index cols, const char* what) {
  if (a.rows() != b.rows() || a.cols() != cols || b.cols() != cols) {
    throw Error(std::string(what) + ": expected two matrices of N x " + std::to_string(cols) + ", got " +
                std::to_string(a.rows()) + " x " + std::to_string(a.cols()) + " and " + std::to_string(b.rows()) +
                " x " + std::to_string(b.cols()));
  }
}

}  // namespace

Eigen::VectorXd angular_error_deg(const BodyModel& body, const Eigen::Ref<const Eigen::MatrixXd>& y_est,
                                  const Eigen::Ref<const Eigen::MatrixXd>& y_true) {
  check_same(y_est, y_true, body.pose_dim(), "angular_error_deg");
  const Eigen::MatrixXd re = body.decode_rotations(y_est);
  const Eigen::MatrixXd rt = body.decode_rotations(y_true);
  const int K = body.joint_count();
  Eigen::VectorXd out(y_est.rows());
  for (Eigen::Index f = 0; f < y_est.rows(); ++f) {
    double sum = 0.0;
    for (int k = 0; k < K; ++k) sum += geodesic_angle(quat_at(re, f, k), quat_at(rt, f, k));
    out[f] = sum / K * (180.0 / M_PI);
  }
  return out;
}

Eigen::VectorXd position_error_mm(const BodyModel& body, const Eigen::Ref<const Eigen::MatrixXd>& pe,
                                  const Eigen::Ref<const Eigen::MatrixXd>& pt) {
  const int K = body.joint_count();
  check_same(pe, pt, 3 * K, "position_error_mm");
  if (K < 2) throw Error("position_error_mm: the joint set has no joint besides the pelvis");
  Eigen::VectorXd out(pe.rows());
  for (Eigen::Index f = 0; f < pe.rows(); ++f) {
    double sum = 0.0;
    for (int k = 1; k < K; ++k) sum += (pe.block<1, 3>(f, 3 * k) - pt.block<1, 3>(f, 3 * k)).norm();
    out[f] = sum / (K - 1);
  }
  return out;
}

Eigen::VectorXd position_error_mm_from_pose(const BodyModel& body, const Eigen::Ref<const Eigen::MatrixXd>& y_est,
                                            const Eigen::Ref<const Eigen::MatrixXd>& positions_true) {
  return position_error_mm(body, body.decode_positions(y_est), positions_true);
}

}  // namespace manitrack::data
