// A hidden Markov model over activities: the activity of frame t stays that of frame t-1 with
// probability `stay`, otherwise it switches to one of the other M-1 activities uniformly. Given
// per-frame evidence e_t(a) ∝ p(observation_t | activity a),
//   filter (online, causal):   p(a_t | o_1..o_t)        forward pass, one frame at a time;
//   smooth (offline):          p(a_t | o_1..o_T)        forward-backward over a recorded sequence.
// With stay = 0.999 (a mean stay of 1,000 frames, 33 s at 30 fps) one frame of contrary evidence
// cannot flip the estimate, a consistent run of a few frames does: this is what a frame-by-frame
// lookup lacks. Evidence is given as log values (any per-frame constant cancels); a frame whose
// evidence is -inf or NaN for every activity (no observation) carries the prediction only.
#pragma once

#include <Eigen/Core>

namespace manitrack::engine {

class ActivityHmm {
 public:
  ActivityHmm() = default;
  // Throws manitrack::Error unless activities >= 1 and stay in (0, 1] (stay = 1 with M = 1 only
  // makes sense; with M >= 2 stay < 1 lets the model ever switch).
  ActivityHmm(int activities, double stay);

  int activities() const { return m_; }
  double stay() const { return stay_; }

  // Start of a sequence: uniform belief.
  void reset();
  // One forward step: predict through the transition, multiply by exp(log_evidence), normalise.
  // Returns the posterior p(a_t | o_1..o_t).
  const Eigen::VectorXd& forward(const Eigen::Ref<const Eigen::VectorXd>& log_evidence);
  const Eigen::VectorXd& belief() const { return belief_; }

  // Whole sequences (rows = frames, columns = activities): the filtered posteriors (what
  // forward() gives frame by frame) and the smoothed posteriors (forward-backward).
  Eigen::MatrixXd filter(const Eigen::Ref<const Eigen::MatrixXd>& log_evidence) const;
  Eigen::MatrixXd smooth(const Eigen::Ref<const Eigen::MatrixXd>& log_evidence) const;

 private:
  // p(a_t | a_{t-1}) applied to a normalised belief: stay b(a) + (1-stay)/(M-1) (1 - b(a)).
  void predict(Eigen::VectorXd& b) const;
  // exp(log_evidence - max) with non-finite entries 0; all-zero (no information) -> all 1.
  void likelihood(const Eigen::Ref<const Eigen::VectorXd>& log_evidence, Eigen::VectorXd& out) const;

  int m_ = 0;
  double stay_ = 1;
  Eigen::VectorXd belief_;
  mutable Eigen::VectorXd scratch_;
};

}  // namespace manitrack::engine
