// [tracker] activity_model = bank: a bank of per-activity particle filters feeding the activity
// HMM (docs/method.md "A bank of per-activity filters").
//
// The switching filter (particle_filter.cpp) resamples over all activities at once, so the
// particles of an activity that is not happening die out and its manifold is tracked by nobody;
// the share of particles an activity holds says little once it has none (its mass as HMM evidence
// cost 4-5 points, docs/results.md 9d). Here every manifold α keeps its own n/M particles every
// frame (resampled within its block, never across activities), so each filter always tracks its
// best explanation of the motion on its own manifold, and its predictive likelihood
//
//   p(s_t | s_1..t-1, α) = Σ_p w^α_p N(s_t; f^α_{x→s}(x^α_p), Σ^α_s)
//
// (w^α the filter's weights before this frame's update: uniform after its resampling, so this is
// the mean over its block of the sensor term of eq. 4, the normaliser of its update) is what the
// HMM over activities reads as evidence. Interaction (IMM-style): each frame a share of each
// filter's particles is drawn afresh from its manifold's prior p_pose, which is where eq. 3 puts a
// particle that switches into the activity, so a filter that lost the motion finds it again.
//
// Particles stay in the filter's contiguous blocks (offset_), which never change size, so every
// component is still called once per activity per frame with the same batch sizes as the
// switching filter: the bank costs what the filter costs, plus the HMM.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "manitrack/engine/particle_filter.hpp"

namespace manitrack::engine {

void ParticleFilter::propagate_bank() {
  std::uniform_real_distribution<double> unif(0.0, 1.0);
  // 1. Each filter's weights normalised within its block (from the log weights: a filter far
  //    behind the best one underflows in the global normalisation) and its weighted mean
  //    switching probability p̄ (the switching prior of eq. 3 at its particles).
  for (int m = 0; m < m_; ++m) {
    const Eigen::Index off = offset_[m], cnt = offset_[m + 1] - off;
    const double top = logw_.segment(off, cnt).maxCoeff();
    auto w = bank_w_.segment(off, cnt).array();
    if (std::isfinite(top)) {
      w = (logw_.segment(off, cnt).array() - top).exp();
      w /= w.sum();
      bank_switch_[m] = (w * switch_prob_.segment(off, cnt).array()).sum();
    } else {  // every particle of this filter lost: it starts again from its prior
      w.setZero();
      bank_switch_[m] = 1.0;
    }
  }
  // 2. The share of each filter drawn from its prior this frame.
  const bool imm = options_.bank_mixing == TrackerOptions::BankMixing::Imm && m_ > 1;
  const Eigen::VectorXd& mu = hmm_.belief();  // p(α_{t-1} | s_1..t-1)
  for (int m = 0; m < m_; ++m) {
    double share = options_.bank_refresh;
    if (imm) {
      double enter = 0;
      for (int b = 0; b < m_; ++b)
        if (b != m) enter += mu[b] * bank_switch_[b];
      enter /= (m_ - 1);
      const double stay = mu[m] * (1 - bank_switch_[m]);
      const double q = enter + stay > 0 ? enter / (enter + stay) : 1.0;
      share = std::max(share, q);
    }
    bank_fresh_[m] = share;
  }
  // 3. Per filter: `fresh` rows from the prior first, then `keep` rows resampled systematically
  //    from the filter's own weights (the count rounded stochastically, so a share of 0.05 of 40
  //    particles is 2 on average, not always 2).
  int fresh_total = 0;
  for (int m = 0; m < m_; ++m) {
    const Eigen::Index off = offset_[m], cnt = offset_[m + 1] - off;
    const bool lost = bank_w_.segment(off, cnt).sum() == 0.0;
    Eigen::Index fresh = lost ? cnt
                              : std::min<Eigen::Index>(
                                    cnt, static_cast<Eigen::Index>(std::floor(bank_fresh_[m] * cnt + unif(rng_))));
    const Eigen::Index keep = cnt - fresh;
    if (keep > 0) {
      const double step = 1.0 / static_cast<double>(keep);
      double u = unif(rng_) * step;
      double cdf = bank_w_[off];
      Eigen::Index j = 0;
      for (Eigen::Index i = 0; i < keep; ++i) {
        while (u > cdf && j < cnt - 1) cdf += bank_w_[off + ++j];
        x_next_.row(off + fresh + i) = x_.row(off + j);
        u += step;
      }
    }
    count_switch_[m] = fresh;
    count_stay_[m] = keep;
    fresh_total += static_cast<int>(fresh);
  }
  x_.swap(x_next_);
  diag_.switched = fresh_total;  // particles drawn from a prior this frame
  // 4. Pose dynamics: fresh rows from the prior (eq. 3 for a particle entering the activity),
  //    the others by the activity's dynamics. One batch call per manifold and component.
  for (int m = 0; m < m_; ++m) {
    const ActivityModel& a = model_->manifolds[m];
    const Eigen::Index d = a.latent_dim, off = offset_[m];
    if (count_switch_[m] > 0) a.prior->sample(rng_, x_.block(off, 0, count_switch_[m], d));
    if (count_stay_[m] > 0) a.dynamics->propagate(rng_, x_.block(off + count_switch_[m], 0, count_stay_[m], d));
  }
}

// log p(s_t | s_1..t-1, α) = log Σ_p N(s_t; f(x_p), Σ_s) - log n_α over filter α's block (its
// particles are equally weighted after resampling), by log-sum-exp of the sensor term weight()
// stored (untempered: sensor_weight tempers the update, not the evidence); with bank_likelihood =
// update, of the whole log weight instead (the normaliser of the update, the pose prior in it).
void ParticleFilter::bank_evidence() {
  for (int m = 0; m < m_; ++m) {
    const Eigen::Index off = offset_[m], cnt = offset_[m + 1] - off;
    const bool update = options_.bank_likelihood == TrackerOptions::BankLikelihood::Update;
    const auto ls = (update ? logw_ : log_sensor_).segment(off, cnt).array();
    const double top = ls.maxCoeff();
    bank_loglik_[m] = std::isfinite(top) ? top + std::log((ls - top).exp().sum() / static_cast<double>(cnt))
                                         : -std::numeric_limits<double>::infinity();
  }
}

// readout_bayes with the HMM posterior as the activity weight, in one grouped kernel sum (what
// combine_groups computes from the per-activity sums, without them).
void ParticleFilter::bank_pose(Eigen::Ref<Eigen::MatrixXd> pose) {
  const double b = options_.readout_prior_blend;
  group_weight_ = (1 - b) * hmm_.belief().array() + b / m_;
  group_weight_ = group_weight_.cwiseMax(1e-12 * group_weight_.maxCoeff());
  readout_obs_ = feature_.transpose();
  if (model_->pooled_sensor_outputs) {  // [y, s_t]: the pose is the head
    model_->pooled_readout->predict_grouped(readout_obs_, group_weight_, pooled_out_);
    pose = pooled_out_.leftCols(dy_);
  } else {
    model_->pooled_readout->predict_grouped(readout_obs_, group_weight_, pose);
  }
}

}  // namespace manitrack::engine
