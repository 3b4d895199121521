// Skeleton and forward kinematics, in millimetres, batch over frames.
//
// A Motion holds per frame and joint the LOCAL rotation (relative to the parent) and the
// LOCAL translation (the joint origin in the parent's frame). A joint without position
// channels uses its OFFSET as translation; a joint with position channels (Bandai: every
// joint; CMU: the root) uses the per-frame values instead of the OFFSET, as BVH players do.
// FK: G_j = G_parent(j) * L_j,  p_j = p_parent(j) + G_parent(j) * t_j  (root: G = L, p = t).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/data/bvh.hpp"

namespace manitrack::data {

struct Skeleton {
  std::vector<std::string> names;
  std::vector<int> parents;          // -1 for the root; parents precede children
  Eigen::MatrixXd offsets;           // J x 3, mm (BVH OFFSET x mm_per_unit)
  Eigen::MatrixXd end_sites;         // J x 3, mm, zero where the joint has no End Site
  double mm_per_unit = 1.0;          // the factor the file was converted with
  // Per joint the CHANNELS of the file it was read from, in file order, so that motion can be
  // written back in the training data's layout (write_pose_bvh). Empty when unknown (a
  // skeleton built in code, or loaded from a model file written before this was stored).
  std::vector<std::vector<Channel>> channels;

  int size() const { return static_cast<int>(names.size()); }
  int index_of(const std::string& name) const;        // -1 when absent
  int require(const std::string& name, const std::string& context) const;  // throws
  std::vector<int> children(int j) const;
  bool is_ancestor(int ancestor, int j) const;        // true also when ancestor == j
};

struct Motion {
  std::shared_ptr<const Skeleton> skeleton;
  double fps = 30.0;
  Eigen::MatrixXd rotations;     // N x 4J local quaternions (w, x, y, z)
  Eigen::MatrixXd translations;  // N x 3J local translations, mm

  Eigen::Index frames() const { return rotations.rows(); }
};

struct GlobalPose {
  Eigen::MatrixXd rotations;  // N x 4J global quaternions (w, x, y, z)
  Eigen::MatrixXd positions;  // N x 3J, mm, in the file's world frame
};

// Converts a parsed file: Euler channels -> quaternions (intrinsic, CHANNELS order),
// position channels and offsets x mm_per_unit. Throws if a joint has a channel set
// other than {}, 3 rotations, or 3 positions + 3 rotations.
Motion motion_from_bvh(const BvhFile& bvh, double mm_per_unit);

GlobalPose forward_kinematics(const Motion& motion);

// Keeps frames first, first+step, ... up to last (inclusive, clamped).
Motion select_frames(const Motion& motion, Eigen::Index first, Eigen::Index last, Eigen::Index step = 1);

// Resamples to `target_fps` by interpolation at t_k = k / target_fps over the original
// duration: rotations by slerp (shorter arc), translations linearly. Equal rates return
// a copy. Used for CMU (120 fps) -> 30 fps. Upsampling is bounded: an output of more than
// kMaxUpsampling times the input's frames (+1) is a manitrack::Error naming both rates.
constexpr double kMaxUpsampling = 10.0;
Motion resample(const Motion& motion, double target_fps);

}  // namespace manitrack::data
