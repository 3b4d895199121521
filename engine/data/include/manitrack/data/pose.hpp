// Pose vector y and its inverse: the continuous encoding of a body pose that the
// embedding, regressions and tracker work on.
//
// Encoding (choice recorded here and in docs/formats.md "Pose vector"):
//  * The joint set is an ordered list of joints; the first is the PELVIS (the top of the
//    encoded subtree: Bandai "Hips", CMU "hip"/"Hips"). Every other joint of the set must
//    be a descendant of the pelvis.
//  * Each joint j has a reference rotation Ref_j: the chordal mean of its local rotations
//    over the training frames (a data-driven standing/rest reference; Bandai's rest
//    local rotations are ~90 deg, so a raw log map would sit near the +-pi cut).
//    Non-pelvis joint: y_j = log(Ref_j^T L_j)  (3 numbers, radians, rotation vector of
//    the local rotation relative to the reference, in the reference frame).
//  * Pelvis: G = global rotation of the pelvis (its ancestors folded in). With Ref_p the
//    reference pelvis rotation, D = G Ref_p^T is split as D = H * S, H a rotation about
//    the vertical (+Y, the heading) and S about a horizontal axis (the tilt). H is
//    dropped (unobservable from pitch/roll); y_pelvis = (s_x, s_z) of s = log(S), the two
//    horizontal components of the tilt rotation vector in the world frame (2 numbers: the
//    vertical component is identically 0 and would give a singular diagonal covariance).
//    Root translation is dropped.
//  * d_y = 2 + 3 (K - 1) for K joints (Bandai default: K = 21, d_y = 62).
//  Inverse: L_j = Ref_j exp(y_j); pelvis rotation S Ref_p at the origin; FK with the
//  skeleton OFFSETs gives joint positions in mm, root at origin, heading removed.
//  Joints outside the set are held at their reference rotation when decoding.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "manitrack/data/kinematics.hpp"
#include "manitrack/sdk/archive.hpp"

namespace manitrack::data {

class BodyModel {
 public:
  // joint_set: names in the skeleton, first = pelvis. The references are fitted on the
  // frames of `training` (all must use `skeleton`'s joint layout). Throws on unknown
  // joints, a joint not below the pelvis, or no frames.
  static BodyModel fit(std::shared_ptr<const Skeleton> skeleton, const std::vector<std::string>& joint_set,
                       const std::vector<const Motion*>& training);

  // Stores the skeleton, joint set and references as entries "<prefix>*" of an archive
  // owned by someone else (the model); "<prefix>format" = 1 versions the entries. Does
  // not touch archive.plugin / state_version. Bit-exact: decode after load == before.
  void save(StateArchive& archive, const std::string& prefix = "body.") const;
  static BodyModel load(const StateArchive& archive, const std::string& prefix = "body.");

  // --- description
  const Skeleton& skeleton() const { return *skeleton_; }
  std::shared_ptr<const Skeleton> skeleton_ptr() const { return skeleton_; }
  const std::vector<std::string>& joint_names() const { return joint_names_; }  // the set
  const std::vector<int>& joints() const { return joints_; }  // skeleton indices of the set
  int joint_count() const { return static_cast<int>(joints_.size()); }
  int pose_dim() const { return 2 + 3 * (joint_count() - 1); }
  int pose_offset(int k) const { return k == 0 ? 0 : 2 + 3 * (k - 1); }  // first column of joint k
  std::vector<std::string> pose_labels() const;   // "Hips.tilt_x", "Hips.tilt_z", "Spine.rx", ...
  const Eigen::MatrixXd& reference_rotations() const { return reference_; }  // 1 x 4J_skeleton
  // The reference (rest) pose: global rotations (1 x 4J) and positions (1 x 3J, mm) of
  // every skeleton joint, pelvis at the origin with rotation Ref_p.
  GlobalPose reference_pose() const;

  // --- encoding: Motion (same skeleton layout) -> N x d_y
  Eigen::MatrixXd encode(const Motion& motion) const;
  // Heading-removed truth positions of the joint set (N x 3K, mm, pelvis at origin),
  // from the motion's own per-frame translations.
  Eigen::MatrixXd joint_positions(const Motion& motion) const;

  // --- decoding: N x d_y -> rotations / positions
  // Per joint of the set: local rotation (pelvis: its heading-free global rotation S Ref_p),
  // N x 4K quaternions, w >= 0.
  Eigen::MatrixXd decode_rotations(const Eigen::Ref<const Eigen::MatrixXd>& y) const;
  // FK of decoded poses with the skeleton OFFSETs: N x 3K, mm, pelvis at origin.
  Eigen::MatrixXd decode_positions(const Eigen::Ref<const Eigen::MatrixXd>& y) const;

 private:
  std::shared_ptr<const Skeleton> skeleton_;
  std::vector<std::string> joint_names_;
  std::vector<int> joints_;
  std::vector<int> pelvis_ancestors_;  // root ... parent(pelvis)
  Eigen::MatrixXd reference_;          // 1 x 4J local reference rotations (pelvis: Ref_p, global)
  std::vector<int> fk_order_;          // pelvis subtree, parents first
  void prepare();

  Eigen::Quaterniond pelvis_global(const Motion& m, Eigen::Index f) const;
  void check_layout(const Motion& m, const char* what) const;
};

}  // namespace manitrack::data
