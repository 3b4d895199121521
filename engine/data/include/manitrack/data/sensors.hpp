// Virtual orientation sensors computed from motion capture, and the observation
// conventions shared with recorded sensor input (sensor_csv.hpp). Full description with
// numbers: docs/formats.md "Sensor conventions".
//
// Frames and angles:
//  * World: the BVH world, +Y up. (A recorded quaternion is given in a Z-up world; see
//    sensor_csv.hpp. Only the up axis matters: pitch/roll do not depend on heading.)
//  * Sensor frame (x, y, z), right-handed. Mounting: y along the segment's bone, pointing
//    from the distal joint (`toward`) to the segment's own joint (proximal), i.e. UP when
//    the limb hangs; z = lateral (away from the body's midline: the body's right for a
//    right-side sensor, its left for a left-side one) in the reference pose, made
//    orthogonal to y; x = y cross z (forward for right-side, backward for left-side
//    sensors). Directions are taken from the BodyModel's reference pose.
//  * Sensor orientation Q = G_segment * M (M: mounting, sensor -> segment frame).
//  * u = Q^T * up  (the up direction in sensor coordinates).
//    pitch = asin(-u_x), roll = atan2(u_y, u_z), in degrees: the z-y'-x'' (yaw, pitch,
//    roll) angles of Q in a z-up world, with yaw dropped.
//    Neutral pose (limb hanging, y up): pitch = 0, roll = +90: 90 deg away from the
//    gimbal lock (pitch = +-90, sensor x vertical) and from the roll wrap at +-180. A limb
//    pointing straight up gives pitch 0, roll -90, also 90 deg from both; a limb swung
//    forward to horizontal is at the gimbal lock (any 2-angle chart has one). Measured on
//    bandai-10 arm activities, this mounting has 2.5-3.8x fewer forearm frames (1.1-1.3x
//    fewer upper-arm frames) within 20 deg of a singularity than one with z along the
//    bone (docs/formats.md "Sensor conventions").
//  * Gravity observation: g = Q^T * (0, -1, 0) = -u = (sin p, -sin r cos p, -cos r cos p).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "manitrack/data/pose.hpp"

namespace manitrack::data {

enum class Observation {
  PitchRoll,  // 2 per sensor, degrees: <name>.pitch, <name>.roll (the paper's)
  Gravity,    // 3 per sensor, unit vector: <name>.gx, <name>.gy, <name>.gz (continuous)
};
const char* observation_name(Observation o);                 // "pitch-roll" / "gravity"
Observation parse_observation(const std::string& name);      // throws on other names
int observation_width(Observation o);                        // 2 or 3

struct SensorSpec {
  std::string name;     // column prefix, e.g. "left_forearm"
  std::string segment;  // joint whose global orientation the sensor follows, e.g. "LowerArm_L"
  std::string toward;   // the segment's distal joint (defines the bone axis), e.g. "Hand_L"
  std::string side = "right";  // "left" or "right": which way the sensor's z axis points
};

struct NoiseOptions {
  bool enabled = false;          // false: clean sensors, exactly from the mocap
  std::uint64_t seed = 1;        // with the recording name, fixes every draw (same seed, same output)
  double angle_sd_deg = 2.0;     // per frame Gaussian noise added to every pitch and roll
  double mounting_sd_deg = 5.0;  // per recording mounting offset: rotation vector, this sd per axis
  double drift_sd_deg_per_sqrt_s = 0.0;  // slow drift: random walk of the mounting offset
                                         // (sd per axis after 1 s); 0 = off
};

// Up vector (in sensor coordinates) -> pitch/roll in degrees, and back. Batch versions
// work on N x 3 / N x 2 rows.
Eigen::Vector2d pitch_roll_from_up(const Eigen::Vector3d& up_in_sensor);
Eigen::Vector3d gravity_from_pitch_roll(double pitch_deg, double roll_deg);
Eigen::Vector2d pitch_roll_from_gravity(const Eigen::Vector3d& gravity_in_sensor);
// Orientation of the sensor (sensor -> world, +Y up world) -> pitch/roll degrees.
Eigen::Vector2d pitch_roll_from_orientation(const Eigen::Quaterniond& sensor_to_world_yup);

class SensorModel {
 public:
  // Mountings from the body's reference pose (see above). The body's forward direction
  // is forward = (p_left_hip - p_right_hip) x up,
  // horizontal, in the reference pose. Empty hip names: the known skeletons' hips
  // (UpperLeg_L/R, lThigh/rThigh, LeftUpLeg/RightUpLeg). Throws for an unknown joint, hips
  // that cannot be found, or a `toward` joint that is not a descendant of `segment`.
  SensorModel(const BodyModel& body, std::vector<SensorSpec> specs, const std::string& left_hip = "",
              const std::string& right_hip = "");

  const std::vector<SensorSpec>& specs() const { return specs_; }
  int size() const { return static_cast<int>(specs_.size()); }
  const Eigen::Quaterniond& mounting(int i) const { return mounting_[i]; }  // sensor -> segment
  std::vector<std::string> columns(Observation kind) const;  // e.g. "left_forearm.pitch"

  // Sensor orientations (sensor -> world, +Y up) per frame: N x 4S quaternions.
  // `mounting_offsets` (optional): per sensor rotation vector (S x 3, radians) applied as
  // M * exp(offset), i.e. in the sensor frame.
  Eigen::MatrixXd orientations(const GlobalPose& pose, const Eigen::MatrixXd* mounting_offsets = nullptr) const;

  // Observation matrix N x (width * S). `recording_key` (e.g. the recording name) is mixed
  // with noise.seed so that each recording draws its own, reproducible noise.
  Eigen::MatrixXd observe(const GlobalPose& pose, double fps, Observation kind, const NoiseOptions& noise,
                          const std::string& recording_key) const;

  // Calibration of a recording whose true motion is known (training data: motion capture and
  // sensors recorded together). A sensor mounted with an unknown offset rotation O (in the
  // sensor frame, as observe's noise draws it) reads the gravity direction g = O^-1 g_nominal,
  // whatever the pose, so O is the rotation that best maps the observed directions onto
  // the ones the nominal mounting gives for the true motion: Wahba's problem, solved in closed
  // form (SVD, Kabsch). S x 3 rotation vectors (radians), one row per sensor. Frames with a
  // missing (non-finite) value are left out; a sensor with fewer than 3 usable frames gets
  // no offset (zero). A rotation about a gravity direction that never changes is not observable
  // and is not needed: it leaves that direction's readings as they are.
  Eigen::MatrixXd estimate_mounting_offsets(const GlobalPose& pose, const Eigen::MatrixXd& observation,
                                            Observation kind) const;
  // The observation as the nominal mounting would have read it: g' = O g per sensor and
  // frame (`offsets` from estimate_mounting_offsets); a reading with a missing value has no
  // direction to rotate and is left as read (missing values stay missing).
  Eigen::MatrixXd remove_mounting_offsets(const Eigen::MatrixXd& observation, Observation kind,
                                          const Eigen::MatrixXd& offsets) const;

 private:
  std::vector<SensorSpec> specs_;
  std::vector<int> segment_;
  std::vector<Eigen::Quaterniond> mounting_;
};

// Converts an observation matrix between kinds (columns per sensor, same sensor order).
Eigen::MatrixXd convert_observation(const Eigen::Ref<const Eigen::MatrixXd>& obs, Observation from, Observation to);

}  // namespace manitrack::data
