#include "manitrack/engine/estimate_csv.hpp"

#include <cmath>
#include <cstdio>

#include "manitrack/sdk/error.hpp"

namespace manitrack::engine {
namespace {

void number(std::string& out, double v) {
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, "%.7g", v);
  out.append(buf, n);
}

}  // namespace

ObservationGate::ObservationGate(data::Observation kind, Eigen::Index sensor_dim, double half_life_frames)
    : width_(data::observation_width(kind)), sensors_(sensor_dim / data::observation_width(kind)),
      half_life_(half_life_frames) {
  if (sensor_dim % width_ != 0) {
    throw Error("ObservationGate: " + std::to_string(sensor_dim) + " sensor values are not a whole number of " +
                std::to_string(width_) + "-value sensors");
  }
  if (!(half_life_frames > 0)) throw Error("ObservationGate: the half-life must be > 0 frames");
}

void ObservationGate::reset() {
  last_confidence_ = 0.0;
  unobserved_run_ = 0;
  frames_with_data_ = 0;
}

int ObservationGate::apply(const Eigen::Ref<const Eigen::VectorXd>& s, FrameEstimate& e) {
  int observed = 0;
  for (Eigen::Index i = 0; i < sensors_; ++i) observed += s.segment(i * width_, width_).allFinite() ? 1 : 0;
  if (observed > 0) {
    last_confidence_ = e.confidence;
    unobserved_run_ = 0;
    ++frames_with_data_;
  } else {
    ++unobserved_run_;
    e.confidence = last_confidence_ * std::exp2(-static_cast<double>(unobserved_run_) / half_life_);
  }
  return observed;
}

EstimateCsv::EstimateCsv(std::vector<std::string> activities, Eigen::Index latent_dim, Eigen::Index pose_dim,
                         std::shared_ptr<const data::BodyModel> body)
    : activities_(std::move(activities)), latent_dim_(latent_dim), pose_dim_(pose_dim), body_(std::move(body)) {
  if (body_ && body_->pose_dim() != pose_dim_) {
    throw Error("EstimateCsv: the body model encodes " + std::to_string(body_->pose_dim()) +
                " pose dimensions, the estimator produces " + std::to_string(pose_dim_));
  }
}

std::string EstimateCsv::header() const {
  std::string h = "frame,activity,activity_id,confidence,reinitialised,sensors_observed";
  for (Eigen::Index i = 0; i < latent_dim_; ++i) h += ",x." + std::to_string(i);
  if (body_) {
    for (const auto& label : body_->pose_labels()) h += ",y." + label;
    for (const auto& j : body_->joint_names()) h += "," + j + ".qw," + j + ".qx," + j + ".qy," + j + ".qz";
    for (const auto& j : body_->joint_names()) h += "," + j + ".x," + j + ".y," + j + ".z";
  } else {
    for (Eigen::Index i = 0; i < pose_dim_; ++i) h += ",y." + std::to_string(i);
  }
  return h + "\n";
}

void EstimateCsv::append(std::string& out, long long frame, int sensors_observed, const FrameEstimate& e) const {
  out += std::to_string(frame);
  out += ',';
  if (e.activity >= 0 && e.activity < static_cast<int>(activities_.size())) out += activities_[e.activity];
  out += ',';
  out += std::to_string(e.activity);
  out += ',';
  number(out, e.confidence);
  out += e.reinitialised ? ",1," : ",0,";
  out += std::to_string(sensors_observed);
  for (Eigen::Index i = 0; i < latent_dim_; ++i) {
    out += ',';
    if (i < e.latent.size()) number(out, e.latent[i]);
  }
  for (Eigen::Index i = 0; i < pose_dim_; ++i) {
    out += ',';
    number(out, e.pose[i]);
  }
  if (body_) {
    Eigen::Map<const Eigen::MatrixXd> y(e.pose.data(), 1, pose_dim_);
    const Eigen::MatrixXd q = body_->decode_rotations(y);
    const Eigen::MatrixXd p = body_->decode_positions(y);
    for (Eigen::Index i = 0; i < q.cols(); ++i) {
      out += ',';
      number(out, q(0, i));
    }
    for (Eigen::Index i = 0; i < p.cols(); ++i) {
      out += ',';
      number(out, p(0, i));
    }
  }
  out += '\n';
}

}  // namespace manitrack::engine
