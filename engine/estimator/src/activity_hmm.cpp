#include "manitrack/engine/activity_hmm.hpp"

#include <cmath>
#include <string>

#include "manitrack/sdk/error.hpp"

namespace manitrack::engine {

ActivityHmm::ActivityHmm(int activities, double stay) : m_(activities), stay_(stay) {
  if (activities < 1) throw Error("activity HMM: expected at least one activity, found " + std::to_string(activities) + ".");
  if (!(stay > 0 && stay <= 1))
    throw Error("activity HMM: the stay probability must be in (0, 1], found " + std::to_string(stay) + ".");
  reset();
}

void ActivityHmm::reset() { belief_ = Eigen::VectorXd::Constant(m_, 1.0 / m_); }

void ActivityHmm::predict(Eigen::VectorXd& b) const {
  if (m_ == 1) return;
  const double leave = (1 - stay_) / (m_ - 1);
  b = (stay_ * b.array() + leave * (1 - b.array())).matrix();
}

void ActivityHmm::likelihood(const Eigen::Ref<const Eigen::VectorXd>& log_evidence, Eigen::VectorXd& out) const {
  if (log_evidence.size() != m_)
    throw Error("activity HMM: evidence for " + std::to_string(log_evidence.size()) + " activities, the model has " +
                std::to_string(m_) + ".");
  double top = -INFINITY;
  for (Eigen::Index a = 0; a < m_; ++a)
    if (std::isfinite(log_evidence[a]) && log_evidence[a] > top) top = log_evidence[a];
  out.resize(m_);
  if (!std::isfinite(top)) {  // no information this frame
    out.setOnes();
    return;
  }
  for (Eigen::Index a = 0; a < m_; ++a)
    out[a] = std::isfinite(log_evidence[a]) ? std::exp(log_evidence[a] - top) : 0.0;
}

const Eigen::VectorXd& ActivityHmm::forward(const Eigen::Ref<const Eigen::VectorXd>& log_evidence) {
  likelihood(log_evidence, scratch_);
  predict(belief_);
  belief_.array() *= scratch_.array();
  const double total = belief_.sum();
  if (!(total > 0) || !std::isfinite(total)) {
    // The evidence excludes every activity the belief allows (underflow): restart from it alone.
    belief_ = scratch_ / scratch_.sum();
  } else {
    belief_ /= total;
  }
  return belief_;
}

Eigen::MatrixXd ActivityHmm::filter(const Eigen::Ref<const Eigen::MatrixXd>& log_evidence) const {
  ActivityHmm hmm(m_, stay_);
  Eigen::MatrixXd out(log_evidence.rows(), m_);
  for (Eigen::Index t = 0; t < log_evidence.rows(); ++t) out.row(t) = hmm.forward(log_evidence.row(t).transpose()).transpose();
  return out;
}

Eigen::MatrixXd ActivityHmm::smooth(const Eigen::Ref<const Eigen::MatrixXd>& log_evidence) const {
  const Eigen::Index n = log_evidence.rows();
  Eigen::MatrixXd alpha = filter(log_evidence);
  if (n == 0) return alpha;
  // Backward messages, normalised per frame: beta_t(a) ∝ Σ_b A(a,b) e_{t+1}(b) beta_{t+1}(b).
  Eigen::VectorXd beta = Eigen::VectorXd::Constant(m_, 1.0 / m_), e, msg;
  Eigen::MatrixXd out(n, m_);
  for (Eigen::Index t = n - 1; t >= 0; --t) {
    Eigen::VectorXd g = alpha.row(t).transpose().cwiseProduct(beta);
    const double total = g.sum();
    if (total > 0 && std::isfinite(total)) {
      out.row(t) = (g / total).transpose();
    } else {
      out.row(t) = alpha.row(t);
    }
    if (t == 0) break;
    likelihood(log_evidence.row(t).transpose(), e);
    msg = e.cwiseProduct(beta);
    msg /= msg.sum();
    // The transition is symmetric, so the backward step is the same map as predict().
    predict(msg);
    beta = msg / msg.sum();
  }
  return out;
}

}  // namespace manitrack::engine
