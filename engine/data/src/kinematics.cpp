#include "manitrack/data/kinematics.hpp"

#include <algorithm>
#include <cmath>

#include "manitrack/data/rotation.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::data {

int Skeleton::index_of(const std::string& name) const {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<int>(i);
  return -1;
}

int Skeleton::require(const std::string& name, const std::string& context) const {
  const int j = index_of(name);
  if (j < 0) {
    std::string known;
    for (const auto& n : names) known += (known.empty() ? "" : " ") + n;
    throw Error(context + ": the skeleton has no joint '" + name + "' (joints: " + known + ")");
  }
  return j;
}

std::vector<int> Skeleton::children(int j) const {
  std::vector<int> out;
  for (int i = 0; i < size(); ++i)
    if (parents[i] == j) out.push_back(i);
  return out;
}

bool Skeleton::is_ancestor(int ancestor, int j) const {
  for (int k = j; k >= 0; k = parents[k])
    if (k == ancestor) return true;
  return false;
}

Motion motion_from_bvh(const BvhFile& bvh, double mm_per_unit) {
  if (!(mm_per_unit > 0)) throw Error(bvh.path + ": the unit factor (mm per file unit) must be positive");
  auto skel = std::make_shared<Skeleton>();
  const int J = static_cast<int>(bvh.joints.size());
  skel->mm_per_unit = mm_per_unit;
  skel->offsets.resize(J, 3);
  skel->end_sites.setZero(J, 3);
  for (int j = 0; j < J; ++j) {
    const BvhJoint& bj = bvh.joints[j];
    skel->names.push_back(bj.name);
    skel->parents.push_back(bj.parent);
    skel->channels.push_back(bj.channels);
    skel->offsets.row(j) = bj.offset.transpose() * mm_per_unit;
    if (bj.has_end_site) skel->end_sites.row(j) = bj.end_site.transpose() * mm_per_unit;
  }

  const Eigen::Index N = bvh.frames.rows();
  Motion m;
  m.fps = bvh.fps();
  m.rotations.resize(N, 4 * J);
  m.translations.resize(N, 3 * J);
  for (int j = 0; j < J; ++j) {
    const BvhJoint& bj = bvh.joints[j];
    int rot_axes[3];
    int rot_col[3];
    int pos_col[3] = {-1, -1, -1};
    int n_rot = 0, n_pos = 0;
    for (std::size_t k = 0; k < bj.channels.size(); ++k) {
      const int ch = static_cast<int>(bj.channels[k]);
      const int col = bj.first_channel + static_cast<int>(k);
      if (ch < 3) {
        pos_col[ch] = col;
        ++n_pos;
      } else {
        if (n_rot < 3) {
          rot_axes[n_rot] = ch - 3;
          rot_col[n_rot] = col;
        }
        ++n_rot;
      }
    }
    const bool ok = (n_rot == 0 || n_rot == 3) && (n_pos == 0 || n_pos == 3) &&
                    (n_rot < 3 || (rot_axes[0] != rot_axes[1] && rot_axes[1] != rot_axes[2] && rot_axes[0] != rot_axes[2])) &&
                    (n_pos < 3 || (pos_col[0] >= 0 && pos_col[1] >= 0 && pos_col[2] >= 0));
    if (!ok) {
      throw Error(bvh.path + ": joint '" + bj.name + "' has " + std::to_string(bj.channels.size()) +
                  " channels; expected none, 3 rotations (X, Y, Z in any order) or 3 positions + 3 rotations");
    }
    for (Eigen::Index f = 0; f < N; ++f) {
      if (n_rot == 3) {
        const double a[3] = {bvh.frames(f, rot_col[0]), bvh.frames(f, rot_col[1]), bvh.frames(f, rot_col[2])};
        set_quat(m.rotations, f, j, euler_intrinsic_deg(rot_axes, a));
      } else {
        set_quat(m.rotations, f, j, Eigen::Quaterniond::Identity());
      }
      for (int k = 0; k < 3; ++k) {
        m.translations(f, 3 * j + k) =
            n_pos == 3 ? bvh.frames(f, pos_col[k]) * mm_per_unit : skel->offsets(j, k);
      }
    }
  }
  m.skeleton = std::move(skel);
  return m;
}

GlobalPose forward_kinematics(const Motion& motion) {
  const Skeleton& s = *motion.skeleton;
  const Eigen::Index N = motion.frames();
  GlobalPose g;
  g.rotations.resize(N, 4 * s.size());
  g.positions.resize(N, 3 * s.size());
  // Joint-outer, frame-inner: each column block is contiguous (column-major storage).
  for (int j = 0; j < s.size(); ++j) {
    const int p = s.parents[j];
    for (Eigen::Index f = 0; f < N; ++f) {
      const Eigen::Quaterniond local = quat_at(motion.rotations, f, j);
      const Eigen::Vector3d t = motion.translations.block<1, 3>(f, 3 * j).transpose();
      if (p < 0) {
        set_quat(g.rotations, f, j, local);
        g.positions.block<1, 3>(f, 3 * j) = t.transpose();
      } else {
        const Eigen::Quaterniond gp = quat_at(g.rotations, f, p);
        set_quat(g.rotations, f, j, (gp * local).normalized());
        g.positions.block<1, 3>(f, 3 * j) = (g.positions.block<1, 3>(f, 3 * p).transpose() + gp * t).transpose();
      }
    }
  }
  return g;
}

Motion select_frames(const Motion& motion, Eigen::Index first, Eigen::Index last, Eigen::Index step) {
  const Eigen::Index N = motion.frames();
  if (last < 0 || last >= N) last = N - 1;
  first = std::max<Eigen::Index>(first, 0);
  if (step < 1) step = 1;
  Motion out;
  out.skeleton = motion.skeleton;
  out.fps = motion.fps / static_cast<double>(step);
  const Eigen::Index n = first > last ? 0 : (last - first) / step + 1;
  out.rotations.resize(n, motion.rotations.cols());
  out.translations.resize(n, motion.translations.cols());
  for (Eigen::Index i = 0; i < n; ++i) {
    out.rotations.row(i) = motion.rotations.row(first + i * step);
    out.translations.row(i) = motion.translations.row(first + i * step);
  }
  return out;
}

Motion resample(const Motion& motion, double target_fps) {
  if (!(target_fps > 0)) throw Error("resample: target frame rate must be positive, got " + std::to_string(target_fps));
  if (!(motion.fps > 0)) throw Error("resample: the motion has no valid frame rate");
  // BVH frame times are written with ~6 digits (0.0333333, 0.00833333): rates within
  // 0.1% are the same rate, not a resampling by 1.000001 that would drop the last frame.
  if (std::abs(motion.fps - target_fps) < 1e-3 * target_fps) {
    Motion same = motion;
    same.fps = target_fps;
    return same;
  }
  const Eigen::Index N = motion.frames();
  const int J = motion.skeleton->size();
  Motion out;
  out.skeleton = motion.skeleton;
  out.fps = target_fps;
  if (N == 0) {
    out.rotations.resize(0, 4 * J);
    out.translations.resize(0, 3 * J);
    return out;
  }
  const double duration = static_cast<double>(N - 1) / motion.fps;
  // Tolerance of 1e-3 frames so that e.g. 317 frames at 120.00005 fps -> 30 fps keeps the
  // last exact multiple (frame 316).
  const double frames_out = std::floor(duration * target_fps + 1e-3) + 1;
  // Bounded output: upsampling multiplies memory; beyond kMaxUpsampling the input is not a
  // motion-capture rate (a 'Frame Time: 1000' file would ask for millions of frames).
  if (frames_out > kMaxUpsampling * static_cast<double>(N) + 1) {
    throw Error("resample: " + std::to_string(N) + " frames at " + std::to_string(motion.fps) + " fps to " +
                std::to_string(target_fps) + " fps would give " + std::to_string(frames_out) +
                " frames, more than " + std::to_string(static_cast<int>(kMaxUpsampling)) +
                " times the input (the limit of upsampling); check the file's frame time");
  }
  const Eigen::Index n = static_cast<Eigen::Index>(frames_out);
  out.rotations.resize(n, 4 * J);
  out.translations.resize(n, 3 * J);
  for (Eigen::Index k = 0; k < n; ++k) {
    const double src = static_cast<double>(k) / target_fps * motion.fps;
    Eigen::Index i0 = static_cast<Eigen::Index>(std::floor(src + 1e-6));
    if (i0 >= N - 1) i0 = N - 1;
    const Eigen::Index i1 = std::min(i0 + 1, N - 1);
    const double t = std::clamp(src - static_cast<double>(i0), 0.0, 1.0);
    for (int j = 0; j < J; ++j) {
      const Eigen::Quaterniond q =
          t < 1e-9 ? quat_at(motion.rotations, i0, j) : slerp_short(quat_at(motion.rotations, i0, j), quat_at(motion.rotations, i1, j), t);
      set_quat(out.rotations, k, j, q);
    }
    out.translations.row(k) = (1.0 - t) * motion.translations.row(i0) + t * motion.translations.row(i1);
  }
  return out;
}

}  // namespace manitrack::data
