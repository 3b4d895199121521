#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "manitrack/engine/activity_hmm.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack;
using engine::ActivityHmm;

namespace {

// A synthetic switch problem: 3 activities, activity 0 for frames [0, switch_at), then 1.
// Per frame the log evidence is Gaussian noise with the true activity 1.0 higher on average:
// each frame alone is right about half the time.
Eigen::MatrixXd switch_evidence(Eigen::Index frames, Eigen::Index switch_at, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  Eigen::MatrixXd ev(frames, 3);
  for (Eigen::Index t = 0; t < frames; ++t) {
    for (Eigen::Index a = 0; a < 3; ++a) ev(t, a) = noise(rng);
    ev(t, t < switch_at ? 0 : 1) += 1.0;
  }
  return ev;
}

Eigen::Index argmax(const Eigen::MatrixXd& p, Eigen::Index t) {
  Eigen::Index best = 0;
  p.row(t).maxCoeff(&best);
  return best;
}

}  // namespace

TEST_CASE("activity HMM: forward() frame by frame equals filter() on the whole sequence") {
  const Eigen::MatrixXd ev = switch_evidence(200, 120, 1);
  ActivityHmm hmm(3, 0.99);
  const Eigen::MatrixXd f = hmm.filter(ev);
  hmm.reset();
  for (Eigen::Index t = 0; t < ev.rows(); ++t) {
    const Eigen::VectorXd& b = hmm.forward(ev.row(t).transpose());
    CHECK((b.transpose() - f.row(t)).cwiseAbs().maxCoeff() < 1e-12);
    CHECK(std::abs(b.sum() - 1) < 1e-12);
  }
}

TEST_CASE("activity HMM: smoothing never does worse than filtering on a noisy switch problem") {
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const Eigen::Index n = 400, at = 150 + 7 * seed;
    const Eigen::MatrixXd ev = switch_evidence(n, at, seed);
    ActivityHmm hmm(3, 0.999);
    const Eigen::MatrixXd f = hmm.filter(ev), s = hmm.smooth(ev);
    int wrong_filter = 0, wrong_smooth = 0, wrong_frame = 0;
    for (Eigen::Index t = 0; t < n; ++t) {
      const Eigen::Index truth = t < at ? 0 : 1;
      wrong_frame += argmax(ev, t) != truth;
      wrong_filter += argmax(f, t) != truth;
      wrong_smooth += argmax(s, t) != truth;
      CHECK(std::abs(s.row(t).sum() - 1) < 1e-9);
    }
    INFO("seed " << seed << ": frame-wise " << wrong_frame << ", filter " << wrong_filter << ", smoother "
                 << wrong_smooth << " wrong frames");
    CHECK(wrong_filter < wrong_frame);
    CHECK(wrong_smooth <= wrong_filter);
  }
}

TEST_CASE("activity HMM: offline the switch frame is found exactly where filtering lags behind it") {
  // Weak but consistent evidence (activity 0 ahead by 0.5 per frame, then activity 1), with
  // single contrary frames (outliers) away from the switch that a frame-wise decision follows.
  const Eigen::Index n = 300, at = 137;
  Eigen::MatrixXd ev = Eigen::MatrixXd::Zero(n, 3);
  for (Eigen::Index t = 0; t < n; ++t) ev(t, t < at ? 0 : 1) = 0.5;
  for (Eigen::Index t : {40, 41, 90, 200, 260}) ev(t, 2) = 3.0;
  ActivityHmm hmm(3, 0.999);
  const Eigen::MatrixXd f = hmm.filter(ev), s = hmm.smooth(ev);
  Eigen::Index filter_switch = -1;
  for (Eigen::Index t = 0; t < n; ++t) {
    CHECK(argmax(s, t) == (t < at ? 0 : 1));  // every frame right, the outliers and the switch included
    if (filter_switch < 0 && argmax(f, t) == 1) filter_switch = t;
  }
  CHECK(filter_switch > at);  // the causal pass needs a few frames of evidence to switch
}

TEST_CASE("activity HMM: a frame without evidence carries the prediction and bad arguments are refused") {
  ActivityHmm hmm(2, 0.9);
  hmm.forward(Eigen::Vector2d(0, -5));
  const Eigen::VectorXd before = hmm.belief();
  const Eigen::VectorXd& after = hmm.forward(Eigen::Vector2d(-INFINITY, std::nan("")));
  // Prediction only: the belief moves toward uniform by the transition, nothing else.
  CHECK(std::abs(after[0] - (0.9 * before[0] + 0.1 * before[1])) < 1e-12);
  CHECK_THROWS_WITH(ActivityHmm(0, 0.9), Catch::Contains("at least one activity"));
  CHECK_THROWS_WITH(ActivityHmm(2, 1.5), Catch::Contains("(0, 1]"));
  CHECK_THROWS_WITH(hmm.forward(Eigen::Vector3d(0, 0, 0)), Catch::Contains("evidence for 3 activities"));
}
