#include "manitrack/data/pose_bvh.hpp"

#include <algorithm>
#include <cmath>

#include "manitrack/data/rotation.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::data {
namespace {

std::vector<Channel> default_channels(bool root) {
  std::vector<Channel> c;
  if (root) c = {Channel::Xposition, Channel::Yposition, Channel::Zposition};
  for (Channel r : {Channel::Zrotation, Channel::Xrotation, Channel::Yrotation}) c.push_back(r);
  return c;
}

bool has_positions(const std::vector<Channel>& c) {
  return std::any_of(c.begin(), c.end(), [](Channel x) { return static_cast<int>(x) < 3; });
}

}  // namespace

double standing_height_mm(const BodyModel& body) {
  const Skeleton& s = body.skeleton();
  const GlobalPose ref = body.reference_pose();
  const int pelvis = body.joints()[0];
  double lowest = 0.0;
  for (int j = 0; j < s.size(); ++j) {
    if (!s.is_ancestor(pelvis, j)) continue;
    const Eigen::Vector3d p = ref.positions.block<1, 3>(0, 3 * j).transpose();
    lowest = std::min(lowest, p.y());
    const Eigen::Vector3d e = s.end_sites.row(j).transpose();
    if (e.squaredNorm() > 0) lowest = std::min(lowest, (p + quat_at(ref.rotations, 0, j) * e).y());
  }
  return -lowest;
}

BvhFile pose_bvh(const BodyModel& body, const Eigen::Ref<const Eigen::MatrixXd>& set_rotations, double fps) {
  const Skeleton& s = body.skeleton();
  const int J = s.size();
  const int K = body.joint_count();
  if (set_rotations.cols() != 4 * K) {
    throw Error("pose BVH: expected 4 quaternion columns for each of the " + std::to_string(K) +
                " joints of the body model's joint set (" + std::to_string(4 * K) + "), found " +
                std::to_string(set_rotations.cols()));
  }
  if (!(fps > 0) || !std::isfinite(fps)) throw Error("pose BVH: the frame rate must be positive, found " + std::to_string(fps));
  const bool known = static_cast<int>(s.channels.size()) == J;
  const double unit = s.mm_per_unit > 0 ? s.mm_per_unit : 1.0;
  const int pelvis = body.joints()[0];

  BvhFile bvh;
  bvh.frame_time = 1.0 / fps;
  for (int j = 0; j < J; ++j) {
    BvhJoint b;
    b.name = s.names[j];
    b.parent = s.parents[j];
    b.offset = s.offsets.row(j).transpose() / unit;
    b.channels = known ? s.channels[j] : default_channels(j == 0);
    b.first_channel = bvh.channel_count;
    bvh.channel_count += static_cast<int>(b.channels.size());
    const Eigen::Vector3d e = s.end_sites.row(j).transpose();
    b.has_end_site = e.squaredNorm() > 0 || s.children(j).empty();
    b.end_site = e / unit;
    bvh.joints.push_back(b);
  }

  // Per joint the local translation (file units) of every frame: the OFFSET, except for
  // the joint carrying the root position (the pelvis if it has position channels, else its
  // nearest ancestor that has), which puts the pelvis at standing height. Rotations above
  // the pelvis are identity, so the pelvis's world position is the sum of the chain.
  std::vector<Eigen::Vector3d> translation(static_cast<std::size_t>(J));
  for (int j = 0; j < J; ++j) translation[static_cast<std::size_t>(j)] = bvh.joints[static_cast<std::size_t>(j)].offset;
  int carrier = -1;
  for (int k = pelvis; k >= 0 && carrier < 0; k = s.parents[k])
    if (has_positions(bvh.joints[static_cast<std::size_t>(k)].channels)) carrier = k;
  if (carrier >= 0) {
    Eigen::Vector3d rest = Eigen::Vector3d::Zero();
    for (int k = pelvis; k >= 0; k = s.parents[k])
      if (k != carrier) rest += translation[static_cast<std::size_t>(k)];
    const Eigen::Vector3d target(0.0, standing_height_mm(body) / unit, 0.0);
    translation[static_cast<std::size_t>(carrier)] = target - rest;
    bvh.joints[static_cast<std::size_t>(carrier)].offset = target - rest;  // the rest pose stands too
  }

  // Local rotations of one frame: the reference everywhere (identity above the pelvis, as
  // BodyModel::fit leaves it), the joint set's from the input.
  const Eigen::MatrixXd& reference = body.reference_rotations();
  const Eigen::Index N = set_rotations.rows();
  bvh.frames.resize(N, bvh.channel_count);
  std::vector<Eigen::Quaterniond> local(static_cast<std::size_t>(J));
  for (Eigen::Index f = 0; f < N; ++f) {
    for (int j = 0; j < J; ++j) local[static_cast<std::size_t>(j)] = quat_at(reference, 0, j);
    for (int k = 0; k < K; ++k) {
      const Eigen::Quaterniond q(set_rotations(f, 4 * k), set_rotations(f, 4 * k + 1), set_rotations(f, 4 * k + 2),
                                 set_rotations(f, 4 * k + 3));
      const double n = q.norm();
      if (!std::isfinite(n) || n < 1e-6) {
        throw Error("pose BVH: frame " + std::to_string(f) + ", joint '" + body.joint_names()[static_cast<std::size_t>(k)] +
                    "': expected a unit quaternion, found (" + std::to_string(q.w()) + ", " + std::to_string(q.x()) +
                    ", " + std::to_string(q.y()) + ", " + std::to_string(q.z()) + ")");
      }
      local[static_cast<std::size_t>(body.joints()[static_cast<std::size_t>(k)])] = q.normalized();
    }
    for (int j = 0; j < J; ++j) {
      const BvhJoint& b = bvh.joints[static_cast<std::size_t>(j)];
      int axes[3], cols[3], r = 0;
      for (std::size_t c = 0; c < b.channels.size(); ++c) {
        const int ch = static_cast<int>(b.channels[c]);
        const Eigen::Index col = b.first_channel + static_cast<Eigen::Index>(c);
        if (ch < 3) {
          bvh.frames(f, col) = translation[static_cast<std::size_t>(j)][ch];
        } else if (r < 3) {
          axes[r] = ch - 3;
          cols[r++] = static_cast<int>(col);
        }
      }
      if (r == 0 && local[static_cast<std::size_t>(j)].angularDistance(Eigen::Quaterniond::Identity()) > 1e-9) {
        throw Error("pose BVH: joint '" + b.name +
                    "' has no rotation channels in the training skeleton but a rotation to write");
      }
      if (r == 3) {
        double angles[3];
        euler_intrinsic_from_quat(local[static_cast<std::size_t>(j)], axes, angles);
        for (int a = 0; a < 3; ++a) bvh.frames(f, cols[a]) = angles[a];
      }
    }
  }
  return bvh;
}

std::vector<std::string> pose_bvh_comment(const std::string& what) {
  return {"manitrack: " + what,
          "Written on the training skeleton, in its file unit, channels and channel order.",
          "Pitch and roll of body-worn sensors see neither the heading nor the translation of",
          "the body: the heading is fixed (the reference pose's) and the root stays at",
          "standing height above the origin; joints outside the tracked set keep their",
          "reference (mean training) rotation. Frame Time is the rate of the input.",
          "docs/formats.md, section \"Motion output (BVH)\", has the details."};
}

std::string format_pose_bvh(const BodyModel& body, const Eigen::Ref<const Eigen::MatrixXd>& set_rotations, double fps,
                            const std::string& what) {
  return format_bvh(pose_bvh(body, set_rotations, fps), pose_bvh_comment(what));
}

}  // namespace manitrack::data
