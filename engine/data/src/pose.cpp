#include "manitrack/data/pose.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "manitrack/data/rotation.hpp"
#include "manitrack/sdk/error.hpp"
#include "split.hpp"

namespace manitrack::data {
namespace {

constexpr std::int64_t kBodyFormat = 1;

std::string join(const std::vector<std::string>& v, char sep) {
  std::string out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (i) out += sep;
    out += v[i];
  }
  return out;
}

Eigen::Quaterniond positive_w(Eigen::Quaterniond q) {
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return q;
}

}  // namespace

void BodyModel::prepare() {
  const Skeleton& s = *skeleton_;
  joints_.clear();
  std::set<int> seen;
  for (const auto& name : joint_names_) {
    const int j = s.require(name, "pose joint set");
    if (!seen.insert(j).second) throw Error("pose joint set: joint '" + name + "' is listed twice");
    joints_.push_back(j);
  }
  if (joints_.empty()) throw Error("pose joint set is empty; expected the pelvis joint first, then the others");
  const int pelvis = joints_[0];
  for (std::size_t k = 1; k < joints_.size(); ++k) {
    if (!s.is_ancestor(pelvis, joints_[k])) {
      throw Error("pose joint set: joint '" + joint_names_[k] + "' is not below the pelvis '" + joint_names_[0] +
                  "' (the first joint of the set)");
    }
  }
  pelvis_ancestors_.clear();
  for (int k = s.parents[pelvis]; k >= 0; k = s.parents[k]) pelvis_ancestors_.push_back(k);
  std::reverse(pelvis_ancestors_.begin(), pelvis_ancestors_.end());
  fk_order_.clear();
  for (int j = 0; j < s.size(); ++j)
    if (s.is_ancestor(pelvis, j)) fk_order_.push_back(j);
}

void BodyModel::check_layout(const Motion& m, const char* what) const {
  const Skeleton& s = *skeleton_;
  const Skeleton& o = *m.skeleton;
  if (o.size() != s.size() || o.names != s.names || o.parents != s.parents) {
    throw Error(std::string("BodyModel::") + what +
                ": the motion's skeleton has a different joint layout than the body model's (" +
                std::to_string(o.size()) + " vs " + std::to_string(s.size()) + " joints)");
  }
}

Eigen::Quaterniond BodyModel::pelvis_global(const Motion& m, Eigen::Index f) const {
  Eigen::Quaterniond g = Eigen::Quaterniond::Identity();
  for (int a : pelvis_ancestors_) g = g * quat_at(m.rotations, f, a);
  return (g * quat_at(m.rotations, f, joints_[0])).normalized();
}

BodyModel BodyModel::fit(std::shared_ptr<const Skeleton> skeleton, const std::vector<std::string>& joint_set,
                         const std::vector<const Motion*>& training) {
  if (!skeleton) throw Error("BodyModel::fit: no skeleton given");
  BodyModel b;
  b.skeleton_ = std::move(skeleton);
  b.joint_names_ = joint_set;
  b.prepare();
  Eigen::Index total = 0;
  for (const Motion* m : training) {
    b.check_layout(*m, "fit");
    total += m->frames();
  }
  if (total == 0) throw Error("BodyModel::fit: no training frames (the reference rotations need data)");

  const Skeleton& s = *b.skeleton_;
  const int pelvis = b.joints_[0];
  b.reference_.resize(1, 4 * s.size());
  for (int j = 0; j < s.size(); ++j) set_quat(b.reference_, 0, j, Eigen::Quaterniond::Identity());

  // Non-pelvis joints of the pelvis subtree: chordal mean of the local rotations.
  Eigen::MatrixXd q(total, 4);
  for (int j : b.fk_order_) {
    if (j == pelvis) continue;
    Eigen::Index r = 0;
    for (const Motion* m : training) {
      q.middleRows(r, m->frames()) = m->rotations.middleCols(4 * j, 4);
      r += m->frames();
    }
    set_quat(b.reference_, 0, j, chordal_mean(q));
  }

  // Pelvis: heading-free mean of its global rotation. Pass 1 removes each frame's own
  // heading; pass 2 measures the heading relative to that mean (well conditioned for
  // standing poses) and averages again.
  std::vector<Eigen::Quaterniond> g;
  g.reserve(static_cast<std::size_t>(total));
  for (const Motion* m : training)
    for (Eigen::Index f = 0; f < m->frames(); ++f) g.push_back(b.pelvis_global(*m, f));
  Eigen::Quaterniond ref = Eigen::Quaterniond::Identity();
  for (int pass = 0; pass < 3; ++pass) {
    for (std::size_t i = 0; i < g.size(); ++i) {
      const Eigen::Quaterniond d = g[i] * ref.conjugate();
      const Eigen::Quaterniond sw = heading_twist(d).conjugate() * d;
      const Eigen::Quaterniond hf = sw * ref;
      q.row(static_cast<Eigen::Index>(i)) << hf.w(), hf.x(), hf.y(), hf.z();
    }
    ref = chordal_mean(q);
  }
  set_quat(b.reference_, 0, pelvis, ref);
  return b;
}

std::vector<std::string> BodyModel::pose_labels() const {
  std::vector<std::string> out{joint_names_[0] + ".tilt_x", joint_names_[0] + ".tilt_z"};
  for (std::size_t k = 1; k < joint_names_.size(); ++k)
    for (const char* c : {".rx", ".ry", ".rz"}) out.push_back(joint_names_[k] + c);
  return out;
}

GlobalPose BodyModel::reference_pose() const {
  const Skeleton& s = *skeleton_;
  GlobalPose g;
  g.rotations.setZero(1, 4 * s.size());
  g.positions.setZero(1, 3 * s.size());
  for (int j = 0; j < s.size(); ++j) set_quat(g.rotations, 0, j, Eigen::Quaterniond::Identity());
  for (int j : fk_order_) {
    const Eigen::Quaterniond local = quat_at(reference_, 0, j);
    if (j == joints_[0]) {
      set_quat(g.rotations, 0, j, local);
      continue;
    }
    const int p = s.parents[j];
    const Eigen::Quaterniond gp = quat_at(g.rotations, 0, p);
    set_quat(g.rotations, 0, j, (gp * local).normalized());
    g.positions.block<1, 3>(0, 3 * j) =
        g.positions.block<1, 3>(0, 3 * p) + (gp * Eigen::Vector3d(s.offsets.row(j).transpose())).transpose();
  }
  return g;
}

Eigen::MatrixXd BodyModel::encode(const Motion& m) const {
  check_layout(m, "encode");
  const Eigen::Index N = m.frames();
  Eigen::MatrixXd y(N, pose_dim());
  const Eigen::Quaterniond ref_p = quat_at(reference_, 0, joints_[0]);
  std::vector<Eigen::Quaterniond> ref_inv(joints_.size());
  for (std::size_t k = 1; k < joints_.size(); ++k) ref_inv[k] = quat_at(reference_, 0, joints_[k]).conjugate();
  for (Eigen::Index f = 0; f < N; ++f) {
    const Eigen::Quaterniond d = pelvis_global(m, f) * ref_p.conjugate();
    const Eigen::Vector3d s = rotvec_log(heading_twist(d).conjugate() * d);
    y(f, 0) = s.x();
    y(f, 1) = s.z();
    for (std::size_t k = 1; k < joints_.size(); ++k) {
      const Eigen::Vector3d v = rotvec_log(ref_inv[k] * quat_at(m.rotations, f, joints_[k]));
      y.block<1, 3>(f, pose_offset(static_cast<int>(k))) = v.transpose();
    }
  }
  return y;
}

namespace {

// FK of the pelvis subtree for one frame; `local(j)` / `trans(j)` give the local rotation
// and translation of joint j, the pelvis gets `pelvis_rot` at the origin.
template <class LocalFn, class TransFn>
void subtree_fk(const Skeleton& s, const std::vector<int>& order, int pelvis, const Eigen::Quaterniond& pelvis_rot,
                LocalFn local, TransFn trans, std::vector<Eigen::Quaterniond>& g, std::vector<Eigen::Vector3d>& p) {
  for (int j : order) {
    if (j == pelvis) {
      g[j] = pelvis_rot;
      p[j].setZero();
      continue;
    }
    const int par = s.parents[j];
    p[j] = p[par] + g[par] * trans(j);
    g[j] = g[par] * local(j);
  }
}

}  // namespace

Eigen::MatrixXd BodyModel::joint_positions(const Motion& m) const {
  check_layout(m, "joint_positions");
  const Skeleton& s = *skeleton_;
  const Eigen::Index N = m.frames();
  const int K = joint_count();
  Eigen::MatrixXd out(N, 3 * K);
  std::vector<Eigen::Quaterniond> g(s.size());
  std::vector<Eigen::Vector3d> p(s.size());
  for (Eigen::Index f = 0; f < N; ++f) {
    const Eigen::Quaterniond gp = pelvis_global(m, f);
    // Heading removed: G' = H^T G with H the heading of G relative to the reference.
    const Eigen::Quaterniond d = gp * quat_at(reference_, 0, joints_[0]).conjugate();
    const Eigen::Quaterniond hf = (heading_twist(d).conjugate() * gp).normalized();
    subtree_fk(
        s, fk_order_, joints_[0], hf, [&](int j) { return quat_at(m.rotations, f, j); },
        [&](int j) { return Eigen::Vector3d(m.translations.block<1, 3>(f, 3 * j).transpose()); }, g, p);
    for (int k = 0; k < K; ++k) out.block<1, 3>(f, 3 * k) = p[joints_[k]].transpose();
  }
  return out;
}

Eigen::MatrixXd BodyModel::decode_rotations(const Eigen::Ref<const Eigen::MatrixXd>& y) const {
  if (y.cols() != pose_dim()) {
    throw Error("BodyModel::decode_rotations: poses have " + std::to_string(y.cols()) + " columns, expected d_y = " +
                std::to_string(pose_dim()));
  }
  const int K = joint_count();
  Eigen::MatrixXd out(y.rows(), 4 * K);
  const Eigen::Quaterniond ref_p = quat_at(reference_, 0, joints_[0]);
  for (Eigen::Index f = 0; f < y.rows(); ++f) {
    set_quat(out, f, 0, positive_w((rotvec_exp(Eigen::Vector3d(y(f, 0), 0.0, y(f, 1))) * ref_p).normalized()));
    for (int k = 1; k < K; ++k) {
      const Eigen::Vector3d v = y.block<1, 3>(f, pose_offset(k)).transpose();
      set_quat(out, f, k, positive_w((quat_at(reference_, 0, joints_[k]) * rotvec_exp(v)).normalized()));
    }
  }
  return out;
}

Eigen::MatrixXd BodyModel::decode_positions(const Eigen::Ref<const Eigen::MatrixXd>& y) const {
  const Eigen::MatrixXd rot = decode_rotations(y);
  const Skeleton& s = *skeleton_;
  const int K = joint_count();
  std::vector<int> slot(s.size(), -1);  // skeleton joint -> index in the set
  for (int k = 0; k < K; ++k) slot[joints_[k]] = k;
  Eigen::MatrixXd out(y.rows(), 3 * K);
  std::vector<Eigen::Quaterniond> g(s.size());
  std::vector<Eigen::Vector3d> p(s.size());
  for (Eigen::Index f = 0; f < y.rows(); ++f) {
    subtree_fk(
        s, fk_order_, joints_[0], quat_at(rot, f, 0),
        [&](int j) { return slot[j] >= 0 ? quat_at(rot, f, slot[j]) : quat_at(reference_, 0, j); },
        [&](int j) { return Eigen::Vector3d(s.offsets.row(j).transpose()); }, g, p);
    for (int k = 0; k < K; ++k) out.block<1, 3>(f, 3 * k) = p[joints_[k]].transpose();
  }
  return out;
}

void BodyModel::save(StateArchive& ar, const std::string& prefix) const {
  const Skeleton& s = *skeleton_;
  ar.put(prefix + "format", kBodyFormat);
  ar.put(prefix + "joint_set", join(joint_names_, '\n'));
  ar.put(prefix + "skeleton.names", join(s.names, '\n'));
  Eigen::MatrixXd parents(s.size(), 1);
  for (int j = 0; j < s.size(); ++j) parents(j, 0) = s.parents[j];
  ar.put(prefix + "skeleton.parents", parents);
  ar.put(prefix + "skeleton.offsets", s.offsets);
  ar.put(prefix + "skeleton.end_sites", s.end_sites);
  ar.put(prefix + "skeleton.mm_per_unit", s.mm_per_unit);
  ar.put(prefix + "reference", reference_);
  // Optional (absent in files of older builds): the CHANNELS of the training files, one
  // line per joint, for writing motion in the training data's layout (pose_bvh.hpp).
  if (static_cast<int>(s.channels.size()) == s.size()) {
    std::vector<std::string> lines;
    for (const auto& list : s.channels) {
      std::string line;
      for (Channel c : list) line += (line.empty() ? "" : " ") + std::string(channel_name(c));
      lines.push_back(line);
    }
    ar.put(prefix + "skeleton.channels", join(lines, '\n'));
  }
}

BodyModel BodyModel::load(const StateArchive& ar, const std::string& prefix) {
  const std::int64_t format = ar.get_int(prefix + "format");
  if (format != kBodyFormat) {
    throw Error("body model entries '" + prefix + "*' have format " + std::to_string(format) + ", this build reads " +
                std::to_string(kBodyFormat) + "; retrain the model");
  }
  auto s = std::make_shared<Skeleton>();
  s->names = detail::split_fields(ar.get_string(prefix + "skeleton.names"), '\n');
  const Eigen::MatrixXd& parents = ar.get_matrix(prefix + "skeleton.parents");
  s->offsets = ar.get_matrix(prefix + "skeleton.offsets");
  s->end_sites = ar.get_matrix(prefix + "skeleton.end_sites");
  s->mm_per_unit = ar.get_real(prefix + "skeleton.mm_per_unit");
  const Eigen::Index J = static_cast<Eigen::Index>(s->names.size());
  if (J < 1 || parents.rows() != J || parents.cols() != 1 || s->offsets.rows() != J || s->offsets.cols() != 3 ||
      s->end_sites.rows() != J || s->end_sites.cols() != 3) {
    throw Error("body model entries '" + prefix + "skeleton.*' have inconsistent sizes (corrupt model file)");
  }
  for (Eigen::Index j = 0; j < J; ++j) {
    // Checked as a double before the cast: a stored 1e300 must not become an arbitrary int.
    const double stored = parents(j, 0);
    if (!(stored >= -1 && stored < static_cast<double>(j)) || stored != std::floor(stored) || (j == 0) != (stored == -1)) {
      throw Error("body model entry '" + prefix + "skeleton.parents': joint " + std::to_string(j) +
                  " must have an earlier joint as parent (the first joint: -1), found " + std::to_string(stored));
    }
    s->parents.push_back(static_cast<int>(stored));
  }
  if (ar.has(prefix + "skeleton.channels")) {
    const std::vector<std::string> lines = detail::split_fields(ar.get_string(prefix + "skeleton.channels"), '\n');
    if (static_cast<Eigen::Index>(lines.size()) != J) {
      throw Error("body model entry '" + prefix + "skeleton.channels' has " + std::to_string(lines.size()) +
                  " lines for " + std::to_string(J) + " joints (corrupt model file)");
    }
    static const Channel all[] = {Channel::Xposition, Channel::Yposition, Channel::Zposition,
                                  Channel::Xrotation, Channel::Yrotation, Channel::Zrotation};
    for (const std::string& line : lines) {
      std::vector<Channel> list;
      std::istringstream words(line);
      std::string w;
      while (words >> w) {
        const Channel* c = std::find_if(std::begin(all), std::end(all), [&](Channel x) { return w == channel_name(x); });
        if (c == std::end(all)) {
          throw Error("body model entry '" + prefix + "skeleton.channels': unknown channel '" + w + "' (corrupt model file)");
        }
        list.push_back(*c);
      }
      s->channels.push_back(list);
    }
  }
  BodyModel b;
  b.skeleton_ = std::move(s);
  b.joint_names_ = detail::split_fields(ar.get_string(prefix + "joint_set"), '\n');
  b.prepare();
  b.reference_ = ar.get_matrix(prefix + "reference");
  if (b.reference_.rows() != 1 || b.reference_.cols() != 4 * J) {
    throw Error("body model entry '" + prefix + "reference' must be 1 x " + std::to_string(4 * J));
  }
  for (Eigen::Index j = 0; j < J; ++j) {
    // The writer stores unit quaternions; anything else would decode to NaN rotations.
    const double norm = b.reference_.block(0, 4 * j, 1, 4).norm();
    if (!(std::abs(norm - 1.0) < 1e-6)) {
      throw Error("body model entry '" + prefix + "reference': joint " + std::to_string(j) +
                  " is not a unit quaternion (norm " + std::to_string(norm) + "; corrupt model file)");
    }
  }
  return b;
}

}  // namespace manitrack::data
