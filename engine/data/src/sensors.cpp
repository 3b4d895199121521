#include "manitrack/data/sensors.hpp"

#include <cmath>
#include <random>

#include <Eigen/SVD>

#include "manitrack/data/rotation.hpp"
#include "manitrack/sdk/error.hpp"
#include "fnv1a.hpp"

namespace manitrack::data {
namespace {

constexpr double kDeg = M_PI / 180.0;

// Portable seeded normals: splitmix64 + Box-Muller (std::normal_distribution is
// implementation-defined, so the same seed would give other noise on another library).
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return (static_cast<double>(next() >> 11) + 0.5) * (1.0 / 9007199254740992.0); }
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = uniform(), u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * M_PI * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * M_PI * u2);
  }

 private:
  std::uint64_t state_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

using detail::fnv1a;

}  // namespace

const char* observation_name(Observation o) { return o == Observation::PitchRoll ? "pitch-roll" : "gravity"; }

Observation parse_observation(const std::string& name) {
  if (name == "pitch-roll" || name == "pitch_roll" || name == "pitchroll") return Observation::PitchRoll;
  if (name == "gravity") return Observation::Gravity;
  throw Error("unknown sensor observation '" + name + "'; expected 'pitch-roll' or 'gravity'");
}

int observation_width(Observation o) { return o == Observation::PitchRoll ? 2 : 3; }

Eigen::Vector2d pitch_roll_from_up(const Eigen::Vector3d& u_in) {
  const Eigen::Vector3d u = u_in.normalized();
  const double pitch = std::asin(std::clamp(-u.x(), -1.0, 1.0));
  // At the gimbal lock (sensor x vertical) roll is undefined; atan2(0, 0) = 0 is returned.
  const double roll = std::atan2(u.y(), u.z());
  return {pitch / kDeg, roll / kDeg};
}

Eigen::Vector3d gravity_from_pitch_roll(double pitch_deg, double roll_deg) {
  const double p = pitch_deg * kDeg, r = roll_deg * kDeg;
  return {std::sin(p), -std::sin(r) * std::cos(p), -std::cos(r) * std::cos(p)};
}

Eigen::Vector2d pitch_roll_from_gravity(const Eigen::Vector3d& g) { return pitch_roll_from_up(-g); }

Eigen::Vector2d pitch_roll_from_orientation(const Eigen::Quaterniond& q) {
  return pitch_roll_from_up(q.conjugate() * Eigen::Vector3d::UnitY());
}

SensorModel::SensorModel(const BodyModel& body, std::vector<SensorSpec> specs, const std::string& left_hip,
                         const std::string& right_hip)
    : specs_(std::move(specs)) {
  const Skeleton& s = body.skeleton();
  const GlobalPose ref = body.reference_pose();
  // Body forward in the reference pose: from the right-to-left hip axis, forward = left x up.
  int l = -1, r = -1;
  if (!left_hip.empty() || !right_hip.empty()) {
    l = s.require(left_hip, "sensor model left hip");
    r = s.require(right_hip, "sensor model right hip");
  } else {
    for (const char* n : {"UpperLeg_L", "lThigh", "LeftUpLeg"}) l = l >= 0 ? l : s.index_of(n);
    for (const char* n : {"UpperLeg_R", "rThigh", "RightUpLeg"}) r = r >= 0 ? r : s.index_of(n);
    if (l < 0 || r < 0) {
      throw Error("sensor model: cannot find the hip joints that define the body's forward direction; pass "
                  "left_hip and right_hip");
    }
  }
  Eigen::Vector3d left = (ref.positions.block<1, 3>(0, 3 * l) - ref.positions.block<1, 3>(0, 3 * r)).transpose();
  left.y() = 0.0;
  if (left.norm() < 1e-9) throw Error("sensor model: the hips coincide in the horizontal plane; no forward direction");
  const Eigen::Vector3d forward = left.normalized().cross(Eigen::Vector3d::UnitY()).normalized();
  for (const SensorSpec& sp : specs_) {
    const int seg = s.require(sp.segment, "sensor '" + sp.name + "' segment");
    const int tow = s.require(sp.toward, "sensor '" + sp.name + "' toward");
    if (tow == seg || !s.is_ancestor(seg, tow)) {
      throw Error("sensor '" + sp.name + "': joint '" + sp.toward + "' must be a descendant of the segment '" +
                  sp.segment + "' (it defines the bone direction)");
    }
    if (sp.side != "left" && sp.side != "right") {
      throw Error("sensor '" + sp.name + "': side must be 'left' or 'right', found '" + sp.side + "'");
    }
    // Bone from the distal joint to the segment joint, in the segment's frame (reference pose).
    const Eigen::Quaterniond g_seg = quat_at(ref.rotations, 0, seg);
    const Eigen::Vector3d bone_world =
        (ref.positions.block<1, 3>(0, 3 * seg) - ref.positions.block<1, 3>(0, 3 * tow)).transpose();
    if (bone_world.norm() < 1e-9) throw Error("sensor '" + sp.name + "': segment has zero length");
    const Eigen::Vector3d y = (g_seg.conjugate() * bone_world).normalized();
    // right = forward x up; a left-side sensor points its z to the body's left.
    const Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitY()).normalized();
    Eigen::Vector3d z = g_seg.conjugate() * (sp.side == "left" ? -right : right);
    z = z - z.dot(y) * y;
    if (z.norm() < 1e-6) {  // bone along the lateral axis in the reference: use forward instead
      z = g_seg.conjugate() * forward;
      z = z - z.dot(y) * y;
    }
    z.normalize();
    const Eigen::Vector3d x = y.cross(z);
    Eigen::Matrix3d m;
    m.col(0) = x;
    m.col(1) = y;
    m.col(2) = z;
    segment_.push_back(seg);
    mounting_.push_back(Eigen::Quaterniond(m).normalized());
  }
}

std::vector<std::string> SensorModel::columns(Observation kind) const {
  std::vector<std::string> out;
  for (const auto& sp : specs_) {
    if (kind == Observation::PitchRoll) {
      out.push_back(sp.name + ".pitch");
      out.push_back(sp.name + ".roll");
    } else {
      for (const char* c : {".gx", ".gy", ".gz"}) out.push_back(sp.name + c);
    }
  }
  return out;
}

Eigen::MatrixXd SensorModel::orientations(const GlobalPose& pose, const Eigen::MatrixXd* offsets) const {
  const Eigen::Index N = pose.rotations.rows();
  Eigen::MatrixXd out(N, 4 * size());
  for (int i = 0; i < size(); ++i) {
    Eigen::Quaterniond m = mounting_[i];
    if (offsets) m = m * rotvec_exp(offsets->row(i).transpose());
    for (Eigen::Index f = 0; f < N; ++f) set_quat(out, f, i, (quat_at(pose.rotations, f, segment_[i]) * m).normalized());
  }
  return out;
}

Eigen::MatrixXd SensorModel::observe(const GlobalPose& pose, double fps, Observation kind, const NoiseOptions& noise,
                                     const std::string& key) const {
  const Eigen::Index N = pose.rotations.rows();
  const int S = size();
  Eigen::MatrixXd pr(N, 2 * S);
  Rng rng(noise.seed ^ fnv1a(key));
  for (int i = 0; i < S; ++i) {
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();
    if (noise.enabled)
      for (int a = 0; a < 3; ++a) offset[a] = rng.normal() * noise.mounting_sd_deg * kDeg;
    const double drift_step =
        noise.enabled && noise.drift_sd_deg_per_sqrt_s > 0 && fps > 0 ? noise.drift_sd_deg_per_sqrt_s * kDeg / std::sqrt(fps) : 0.0;
    for (Eigen::Index f = 0; f < N; ++f) {
      if (drift_step > 0 && f > 0)
        for (int a = 0; a < 3; ++a) offset[a] += rng.normal() * drift_step;
      const Eigen::Quaterniond m = noise.enabled ? mounting_[i] * rotvec_exp(offset) : mounting_[i];
      const Eigen::Quaterniond q = quat_at(pose.rotations, f, segment_[i]) * m;
      Eigen::Vector2d a = pitch_roll_from_orientation(q);
      if (noise.enabled) {
        a[0] += rng.normal() * noise.angle_sd_deg;
        a[1] += rng.normal() * noise.angle_sd_deg;
      }
      pr(f, 2 * i) = a[0];
      pr(f, 2 * i + 1) = a[1];
    }
  }
  return kind == Observation::PitchRoll ? pr : convert_observation(pr, Observation::PitchRoll, kind);
}

namespace {
// Gravity direction in sensor coordinates of column block i of an observation row (either kind).
Eigen::Vector3d gravity_of(const Eigen::MatrixXd& obs, Eigen::Index f, int i, Observation kind) {
  if (kind == Observation::PitchRoll) return gravity_from_pitch_roll(obs(f, 2 * i), obs(f, 2 * i + 1));
  return obs.block<1, 3>(f, 3 * i).transpose().normalized();
}
bool finite_block(const Eigen::MatrixXd& obs, Eigen::Index f, int i, Observation kind) {
  const int w = observation_width(kind);
  return obs.block(f, w * i, 1, w).allFinite();
}
}  // namespace

Eigen::MatrixXd SensorModel::estimate_mounting_offsets(const GlobalPose& pose, const Eigen::MatrixXd& observation,
                                                       Observation kind) const {
  const Eigen::Index N = pose.rotations.rows();
  const int S = size();
  if (observation.rows() != N || observation.cols() != observation_width(kind) * S) {
    throw Error("estimate_mounting_offsets: observation is " + std::to_string(observation.rows()) + " x " +
                std::to_string(observation.cols()) + ", expected " + std::to_string(N) + " x " +
                std::to_string(observation_width(kind) * S) + " (frames x sensor columns)");
  }
  const Eigen::MatrixXd nominal = orientations(pose);  // sensor -> world, nominal mountings
  Eigen::MatrixXd offsets = Eigen::MatrixXd::Zero(S, 3);
  for (int i = 0; i < S; ++i) {
    // B = sum_f b_f a_f^T with a = observed gravity, b = nominal gravity (both -up):
    // R = argmin sum |R a - b|^2.
    Eigen::Matrix3d B = Eigen::Matrix3d::Zero();
    Eigen::Index used = 0;
    for (Eigen::Index f = 0; f < N; ++f) {
      if (!finite_block(observation, f, i, kind)) continue;
      const Eigen::Vector3d b = -(quat_at(nominal, f, i).conjugate() * Eigen::Vector3d::UnitY());
      B += b * gravity_of(observation, f, i, kind).transpose();
      ++used;
    }
    if (used < 3) continue;
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(B, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
    const Eigen::Matrix3d R = svd.matrixU() * d * svd.matrixV().transpose();
    offsets.row(i) = rotvec_log(Eigen::Quaterniond(R).normalized()).transpose();
  }
  return offsets;
}

Eigen::MatrixXd SensorModel::remove_mounting_offsets(const Eigen::MatrixXd& observation, Observation kind,
                                                     const Eigen::MatrixXd& offsets) const {
  const int S = size();
  if (offsets.rows() != S || offsets.cols() != 3 || observation.cols() != observation_width(kind) * S) {
    throw Error("remove_mounting_offsets: " + std::to_string(offsets.rows()) + " x " + std::to_string(offsets.cols()) +
                " offsets for an observation of " + std::to_string(observation.cols()) + " columns; expected " +
                std::to_string(S) + " x 3 and " + std::to_string(observation_width(kind) * S));
  }
  Eigen::MatrixXd out = observation;
  for (int i = 0; i < S; ++i) {
    const Eigen::Matrix3d R = rotvec_exp(offsets.row(i).transpose()).toRotationMatrix();
    for (Eigen::Index f = 0; f < observation.rows(); ++f) {
      if (!finite_block(observation, f, i, kind)) continue;
      const Eigen::Vector3d u = R * gravity_of(observation, f, i, kind);
      if (kind == Observation::PitchRoll) {
        out.block<1, 2>(f, 2 * i) = pitch_roll_from_gravity(u).transpose();
      } else {
        out.block<1, 3>(f, 3 * i) = u.transpose();
      }
    }
  }
  return out;
}

Eigen::MatrixXd convert_observation(const Eigen::Ref<const Eigen::MatrixXd>& obs, Observation from, Observation to) {
  const int wf = observation_width(from), wt = observation_width(to);
  if (obs.cols() % wf != 0) {
    throw Error(std::string("convert_observation: ") + std::to_string(obs.cols()) + " columns is not a multiple of " +
                std::to_string(wf) + " (" + observation_name(from) + ")");
  }
  if (from == to) return obs;
  const Eigen::Index S = obs.cols() / wf;
  Eigen::MatrixXd out(obs.rows(), S * wt);
  for (Eigen::Index f = 0; f < obs.rows(); ++f) {
    for (Eigen::Index i = 0; i < S; ++i) {
      if (from == Observation::PitchRoll) {
        out.block<1, 3>(f, 3 * i) = gravity_from_pitch_roll(obs(f, 2 * i), obs(f, 2 * i + 1)).transpose();
      } else {
        out.block<1, 2>(f, 2 * i) = pitch_roll_from_gravity(obs.block<1, 3>(f, 3 * i).transpose()).transpose();
      }
    }
  }
  return out;
}

}  // namespace manitrack::data
