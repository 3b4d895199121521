// Motion out: poses of a body model written as BVH on the model's own (training) skeleton,
// so that an estimate or a ground truth opens in Blender, MotionBuilder or any BVH viewer.
//
// What the file holds (docs/formats.md "Motion output (BVH)"), and why:
//  * The hierarchy, OFFSETs, channel lists and channel order of the training data (the
//    skeleton remembers its file's CHANNELS; without them: root Xposition Yposition
//    Zposition Zrotation Xrotation Yrotation, other joints Zrotation Xrotation Yrotation),
//    in the training data's file unit (millimetres / Skeleton::mm_per_unit: cm for Bandai).
//  * Joints of the pose joint set: their rotations as given (local; the pelvis its
//    heading-free global rotation). Other joints of the pelvis subtree: their reference
//    rotation (BodyModel). Joints above the pelvis: identity.
//  * A fixed heading and a fixed root: pitch and roll of the sensors see neither the
//    heading nor the translation of the body, so the pelvis stays at (0, h, 0) with h the
//    standing height (the reference pose's lowest joint or end site on the floor, y = 0),
//    facing the reference heading. Position channels of other joints carry their OFFSET.
//  * Frame Time = 1 / fps, the rate of the input.
// The header comment (lines '# ...' after HIERARCHY) says so in the file.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/data/bvh.hpp"
#include "manitrack/data/pose.hpp"

namespace manitrack::data {

// `set_rotations`: N x 4K quaternions (w, x, y, z) per joint of body.joint_names(), the
// layout of BodyModel::decode_rotations and of rotations.csv. Throws manitrack::Error on a
// wrong column count, a non-finite or zero quaternion (naming frame and joint), fps <= 0.
BvhFile pose_bvh(const BodyModel& body, const Eigen::Ref<const Eigen::MatrixXd>& set_rotations, double fps);

// The pelvis height the file uses (mm): minus the lowest y of the reference pose's joints
// and end sites below the pelvis, so that the reference pose stands on y = 0.
double standing_height_mm(const BodyModel& body);

// The header comment of a pose BVH: what `what` is (e.g. "estimate of manitrack-track,
// model out/model.mtm"), then why heading and translation are fixed.
std::vector<std::string> pose_bvh_comment(const std::string& what);

// pose_bvh + format_bvh with pose_bvh_comment(what).
std::string format_pose_bvh(const BodyModel& body, const Eigen::Ref<const Eigen::MatrixXd>& set_rotations,
                            double fps, const std::string& what);

}  // namespace manitrack::data
