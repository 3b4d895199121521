#include "manitrack/sdk/plugin.hpp"

#include "manitrack/sdk/error.hpp"

namespace manitrack {

const char* to_string(PluginKind kind) {
  switch (kind) {
    case PluginKind::Embedder: return "embedder";
    case PluginKind::Regressor: return "regressor";
    case PluginKind::Prior: return "prior";
    case PluginKind::Dynamics: return "dynamics";
  }
  return "unknown";
}

// Key functions: defined here, out of line, so the vtables and typeinfo live in
// libmanitrack_sdk only.
Plugin::~Plugin() = default;
Embedder::~Embedder() = default;
Regressor::~Regressor() = default;
Prior::~Prior() = default;
Dynamics::~Dynamics() = default;

Eigen::MatrixXd Embedder::transform(const MatrixRef& /*Y*/) const {
  throw Error("this embedder has no out-of-sample transform (can_transform() is false)");
}

Eigen::MatrixXd Regressor::predict(const MatrixRef& Xq) const {
  if (Xq.cols() != input_dim()) {
    throw Error("Regressor::predict: query points have " + std::to_string(Xq.cols()) +
                " columns, the regressor was fitted on " + std::to_string(input_dim()));
  }
  Eigen::MatrixXd out(Xq.rows(), output_dim());
  predict(Xq, out);
  return out;
}

void Regressor::fit_grouped(const MatrixRef& /*X*/, const MatrixRef& /*Z*/, const std::vector<int>& /*groups*/) {
  throw Error("this regressor does not support grouped fits (fit_grouped); nadaraya_watson does");
}

void Regressor::predict_grouped(const MatrixRef& /*Xq*/, const VectorRef& /*group_weights*/,
                                Eigen::Ref<Eigen::MatrixXd> /*out*/) const {
  throw Error("this regressor does not support group-weighted predictions (predict_grouped); nadaraya_watson does");
}

void Regressor::predict_group_sums(const MatrixRef& /*Xq*/, Eigen::Ref<Eigen::MatrixXd> /*log_mass*/,
                                   Eigen::Ref<Eigen::MatrixXd> /*means*/) const {
  throw Error("this regressor does not support per-group kernel sums (predict_group_sums); nadaraya_watson does");
}

Eigen::VectorXd Prior::log_density(const MatrixRef& Xq) const {
  if (Xq.cols() != dim()) {
    throw Error("Prior::log_density: query points have " + std::to_string(Xq.cols()) +
                " columns, the prior was fitted on " + std::to_string(dim()));
  }
  Eigen::VectorXd out(Xq.rows());
  log_density(Xq, out);
  return out;
}

}  // namespace manitrack
