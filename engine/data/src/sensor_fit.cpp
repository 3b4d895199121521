#include "manitrack/data/sensor_fit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "manitrack/data/rotation.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::data {

SensorPoseModel::SensorPoseModel(std::shared_ptr<const BodyModel> body, const SensorModel& sensors, Observation kind)
    : body_(std::move(body)), kind_(kind) {
  if (!body_) throw Error("SensorPoseModel: no body model (the model file has none)");
  const Skeleton& sk = body_->skeleton();
  const int pelvis = body_->joints()[0];
  for (int j = 0; j < sk.size(); ++j)
    if (sk.is_ancestor(pelvis, j)) order_.push_back(j);  // parents precede children in a Skeleton
  slot_.assign(sk.size(), -1);
  for (int k = 0; k < body_->joint_count(); ++k) slot_[body_->joints()[k]] = k;
  reference_.resize(sk.size());
  for (int j = 0; j < sk.size(); ++j) reference_[j] = quat_at(body_->reference_rotations(), 0, j);
  std::vector<int> position(sk.size(), -1);
  for (std::size_t k = 0; k < order_.size(); ++k) position[order_[k]] = static_cast<int>(k);
  for (int i = 0; i < sensors.size(); ++i) {
    const SensorSpec& spec = sensors.specs()[i];
    const int j = sk.require(spec.segment, "sensor '" + spec.name + "'");
    if (slot_[j] <= 0) {
      throw Error("sensor '" + spec.name + "': its segment '" + spec.segment +
                  "' is not a joint of the pose joint set below the pelvis, so the pose cannot be fitted to it");
    }
    segment_.push_back(j);
    mounting_.push_back(sensors.mounting(i));
  }
  for (int j : segment_) {
    std::vector<int> below;
    for (int x : order_)
      if (sk.is_ancestor(j, x)) below.push_back(x);  // j itself first: parents precede children
    subtree_.push_back(std::move(below));
  }
  sensor_order_.resize(segment_.size());
  std::iota(sensor_order_.begin(), sensor_order_.end(), 0);
  std::stable_sort(sensor_order_.begin(), sensor_order_.end(),
                   [&](int a, int b) { return position[segment_[a]] < position[segment_[b]]; });
}

void SensorPoseModel::update_global(const Eigen::Ref<const Eigen::VectorXd>& y, int j,
                                    std::vector<Eigen::Quaterniond>& g) const {
  const BodyModel& b = *body_;
  if (j == b.joints()[0]) {
    g[j] = (rotvec_exp(Eigen::Vector3d(y(0), 0.0, y(1))) * reference_[j]).normalized();
    return;
  }
  const int k = slot_[j];
  const Eigen::Quaterniond local = k > 0 ? reference_[j] * rotvec_exp(y.segment<3>(b.pose_offset(k))) : reference_[j];
  g[j] = (g[b.skeleton().parents[j]] * local).normalized();
}

void SensorPoseModel::globals(const Eigen::Ref<const Eigen::VectorXd>& y, std::vector<Eigen::Quaterniond>& g) const {
  const BodyModel& b = *body_;
  if (y.size() != b.pose_dim())
    throw Error("SensorPoseModel: a pose has " + std::to_string(y.size()) + " values, expected d_y = " +
                std::to_string(b.pose_dim()));
  g.resize(b.skeleton().size());
  for (int j : order_) update_global(y, j, g);
}

Eigen::VectorXd SensorPoseModel::observe(const Eigen::Ref<const Eigen::VectorXd>& y) const {
  std::vector<Eigen::Quaterniond> g;
  globals(y, g);
  const int w = observation_width(kind_);
  Eigen::VectorXd s(sensor_dim());
  for (std::size_t i = 0; i < segment_.size(); ++i) {
    const Eigen::Vector3d up = (g[segment_[i]] * mounting_[i]).conjugate() * Eigen::Vector3d::UnitY();
    if (kind_ == Observation::PitchRoll) s.segment<2>(w * i) = pitch_roll_from_up(up);
    else s.segment<3>(w * i) = -up;
  }
  return s;
}

bool SensorPoseModel::observed_up(const Eigen::Ref<const Eigen::VectorXd>& s, int i, Eigen::Vector3d& up) const {
  const int w = observation_width(kind_);
  for (int c = 0; c < w; ++c)
    if (!std::isfinite(s(w * i + c))) return false;
  if (kind_ == Observation::PitchRoll) {
    up = -gravity_from_pitch_roll(s(w * i), s(w * i + 1));
  } else {
    up = -s.segment<3>(w * i);
    if (up.norm() < 1e-9) return false;
    up.normalize();
  }
  return true;
}

Eigen::VectorXd SensorPoseModel::residual_angles(const Eigen::Ref<const Eigen::VectorXd>& s,
                                                 const Eigen::Ref<const Eigen::VectorXd>& y) const {
  if (s.size() != sensor_dim())
    throw Error("SensorPoseModel::residual_angles: an observation has " + std::to_string(s.size()) +
                " values, expected " + std::to_string(sensor_dim()));
  std::vector<Eigen::Quaterniond> g;
  globals(y, g);
  Eigen::VectorXd out(sensors());
  for (int i = 0; i < sensors(); ++i) {
    Eigen::Vector3d observed;
    if (!observed_up(s, i, observed)) {
      out(i) = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    const Eigen::Vector3d predicted = (g[segment_[i]] * mounting_[i]).conjugate() * Eigen::Vector3d::UnitY();
    out(i) = std::atan2(predicted.cross(observed).norm(), predicted.dot(observed));
  }
  return out;
}

void SensorPoseModel::fit(const Eigen::Ref<const Eigen::VectorXd>& s, double fraction,
                          Eigen::Ref<Eigen::VectorXd> y) const {
  fit(s, Eigen::VectorXd::Constant(sensors(), fraction), y);
}

void SensorPoseModel::fit(const Eigen::Ref<const Eigen::VectorXd>& s, const Eigen::Ref<const Eigen::VectorXd>& fractions,
                          Eigen::Ref<Eigen::VectorXd> y) const {
  if (fractions.size() != sensors())
    throw Error("SensorPoseModel::fit: " + std::to_string(fractions.size()) + " fractions for " +
                std::to_string(sensors()) + " sensors");
  for (Eigen::Index i = 0; i < fractions.size(); ++i)
    if (!(fractions(i) >= 0 && fractions(i) <= 1))
      throw Error("SensorPoseModel::fit: fraction must be in [0, 1], found " + std::to_string(fractions(i)));
  if (s.size() != sensor_dim())
    throw Error("SensorPoseModel::fit: an observation has " + std::to_string(s.size()) + " values, expected " +
                std::to_string(sensor_dim()));
  const BodyModel& b = *body_;
  const Skeleton& sk = b.skeleton();
  std::vector<Eigen::Quaterniond> g;
  globals(y, g);
  for (int i : sensor_order_) {
    const double fraction = fractions(i);
    Eigen::Vector3d observed;
    if (fraction == 0 || !observed_up(s, i, observed)) continue;
    const int j = segment_[i];
    const Eigen::Quaterniond q = g[j] * mounting_[i];              // sensor -> world
    const Eigen::Vector3d predicted = q.conjugate() * Eigen::Vector3d::UnitY();
    // R u_predicted = u_target, the fraction of the way to the observed direction; the sensor
    // then reads u_target if it turns by R^T in its own frame: (q R^T)^T up = R u_predicted.
    const Eigen::Quaterniond full = Eigen::Quaterniond::FromTwoVectors(predicted, observed);
    const Eigen::Quaterniond r = Eigen::Quaterniond::Identity().slerp(fraction, full);
    const Eigen::Quaterniond segment_global = (q * r.conjugate() * mounting_[i].conjugate()).normalized();
    const Eigen::Quaterniond local = g[sk.parents[j]].conjugate() * segment_global;
    y.segment<3>(b.pose_offset(slot_[j])) = rotvec_log(reference_[j].conjugate() * local);
    // The segment and everything below it turn; the sensors further down read the turned pose.
    for (int x : subtree_[i]) update_global(y, x, g);
  }
}

}  // namespace manitrack::data
