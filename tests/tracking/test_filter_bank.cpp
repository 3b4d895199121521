// [tracker] activity_model = bank: a particle filter per activity whose predictive likelihoods
// are the activity HMM's evidence (engine/tracking/src/filter_bank.cpp).
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/particle_filter.hpp"
#include "manitrack/sdk/error.hpp"
#include "synthetic.hpp"

using namespace manitrack;
using namespace manitrack::engine;

namespace {

TrackerOptions bank_options(int particles = 80) {
  TrackerOptions o;
  o.particles = particles;
  o.sensor_covariance = TrackerOptions::SensorCovariance::Residual;
  o.smoothness_weight = 0;
  o.switch_prior = TrackerOptions::SwitchPrior::PeakNormalised;
  o.switch_floor = 0.01;
  o.pose_estimate = TrackerOptions::PoseEstimate::Latent;  // the synthetic model has no pooled readout
  o.activity_model = TrackerOptions::ActivityModel::Bank;
  o.hmm_evidence_weight = 0;
  o.bank_evidence_weight = 1;
  o.bank_refresh = 0.05;
  return o;
}

// log N(s; mean, sd² I) of a 2-vector.
double log_normal(const Eigen::Vector2d& s, const Eigen::Vector2d& mean, const Eigen::Vector2d& sd) {
  double v = 0;
  for (int j = 0; j < 2; ++j) v += -0.5 * std::pow((s[j] - mean[j]) / sd[j], 2) - std::log(sd[j]) - 0.5 * std::log(2 * M_PI);
  return v;
}

// A switch away from the standing pose, so the switch frame is identifiable: activity 0 for
// frames [0, at), then activity 1, each with x_t = 0.6 + 0.2 sin(2π t / 30) (s jumps from
// (x, 0) to (0, x) at frame `at`).
synthetic::Sequence mid_motion_switch(int frames, int at, double sd, std::uint64_t seed) {
  synthetic::Sequence q;
  q.s.resize(frames, 2);
  q.y.resize(frames, 2);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, sd);
  for (int t = 0; t < frames; ++t) {
    const int a = t < at ? 0 : 1;
    const double x = 0.6 + 0.2 * std::sin(2 * M_PI * t / 30.0);
    q.y.row(t).setZero();
    q.y(t, a) = x;
    q.s.row(t) = q.y.row(t);
    q.s(t, 0) += noise(rng);
    q.s(t, 1) += noise(rng);
    q.activity.push_back(a);
  }
  return q;
}

}  // namespace

TEST_CASE("bank: each filter's predictive likelihood is the mean sensor density over its particles", "[tracking][bank]") {
  const double sd = 0.05;
  auto model = synthetic::two_activity_model(sd);
  ParticleFilter pf(model, bank_options(80));
  pf.reset(3);
  FrameEstimate est;
  for (int t = 0; t < 25; ++t) {
    const Eigen::Vector2d s(0.3 + 0.02 * t, 0.01);
    pf.step(s, est);
    REQUIRE(pf.bank_log_likelihood().size() == 2);
    for (int m = 0; m < 2; ++m) {
      // Every filter keeps its 40 particles, and they are the ones this frame was weighted with
      // (equally weighted before the update: the filter resampled them within its block).
      REQUIRE(pf.block_size(m) == 40);
      double direct = 0;
      for (Eigen::Index i = pf.block_start(m); i < pf.block_start(m) + 40; ++i) {
        Eigen::Vector2d f = Eigen::Vector2d::Zero();
        f[m] = pf.particles()(i, 0);  // f^m_{x->s}(x) puts x in column m
        direct += std::exp(log_normal(s, f, Eigen::Vector2d::Constant(sd))) / 40.0;
      }
      INFO("frame " << t << " filter " << m);
      CHECK(pf.bank_log_likelihood()[m] == Approx(std::log(direct)).epsilon(1e-10).margin(1e-9));
    }
  }
  // Activity 0 explains s = (x, 0.01) and activity 1 cannot: its likelihood is far lower.
  CHECK(pf.bank_log_likelihood()[0] > pf.bank_log_likelihood()[1] + 20);
  CHECK(est.activity == 0);
}

TEST_CASE("bank: at the first frame the predictive likelihood is the prior's marginal likelihood", "[tracking][bank]") {
  // Particles drawn from p_pose = N(0.5, 0.35²) with s = x A + noise: p(s | α) is Gaussian in
  // closed form, N(s_α; 0.5, 0.35² + sd²) N(s_other; 0, sd²); 20,000 particles per filter put
  // the Monte Carlo estimate within a few per cent of it.
  const double sd = 0.05;
  ParticleFilter pf(synthetic::two_activity_model(sd), bank_options(40000));
  pf.reset(5);
  FrameEstimate est;
  const Eigen::Vector2d s(0.7, 0.02);
  pf.step(s, est);
  const double wide = std::sqrt(0.35 * 0.35 + sd * sd);
  const double expect0 = log_normal(s, Eigen::Vector2d(0.5, 0), Eigen::Vector2d(wide, sd));
  const double expect1 = log_normal(s, Eigen::Vector2d(0, 0.5), Eigen::Vector2d(sd, wide));
  CHECK(pf.bank_log_likelihood()[0] == Approx(expect0).margin(0.1));
  CHECK(pf.bank_log_likelihood()[1] == Approx(expect1).margin(0.1));  // about -95: s_0 = 0.7 is far from 0
}

TEST_CASE("bank + HMM: a switch is found exactly offline and within 2 frames online", "[tracking][bank]") {
  const int frames = 150, at = 70;
  auto model = synthetic::two_activity_model(0.05);
  for (auto mixing : {TrackerOptions::BankMixing::Fixed, TrackerOptions::BankMixing::Imm}) {
    for (std::uint64_t seed : {1u, 2u, 3u}) {
      const auto seq = mid_motion_switch(frames, at, 0.05, 10 + seed);
      TrackerOptions o = bank_options(80);
      o.bank_mixing = mixing;
      CompoundEstimator online(model, o);
      o.mode = TrackerOptions::Mode::Offline;
      CompoundEstimator offline(model, o);
      std::vector<FrameEstimate> on, off;
      online.estimate_sequence(seq.s, seed, on);
      offline.estimate_sequence(seq.s, seed, off);
      int first_online = -1;
      for (int t = at; t < frames && first_online < 0; ++t)
        if (on[t].activity == 1) first_online = t;
      INFO((mixing == TrackerOptions::BankMixing::Imm ? "imm" : "fixed") << " seed " << seed << ": online switch at "
                                                                          << first_online);
      CHECK(first_online >= at);
      CHECK(first_online <= at + 2);
      int wrong_online = 0;
      for (int t = 0; t < frames; ++t) {
        INFO("frame " << t);
        CHECK(off[t].activity == seq.activity[t]);  // every frame, the switch frame included
        wrong_online += on[t].activity != seq.activity[t];
        // The pose away from the switch: the new activity's filter needs a frame or two to move
        // its particles (5 % fresh per frame with fixed mixing) onto the new motion.
        if (t < at || t > at + 2) CHECK((off[t].pose - seq.y.row(t).transpose()).norm() < 0.15);
      }
      CHECK(wrong_online <= 2);
    }
  }
}

TEST_CASE("bank: imm mixing redraws the filters the HMM does not believe, the believed one keeps its particles",
          "[tracking][bank]") {
  auto seq = mid_motion_switch(60, 60, 0.05, 4);  // activity 0 throughout
  TrackerOptions o = bank_options(80);
  o.bank_mixing = TrackerOptions::BankMixing::Imm;
  ParticleFilter pf(synthetic::two_activity_model(0.05), o);
  pf.reset(2);
  FrameEstimate est;
  for (Eigen::Index t = 0; t < seq.s.rows(); ++t) pf.step(seq.s.row(t).transpose(), est);
  CHECK(est.activity == 0);
  CHECK(pf.bank_fresh_share()[0] == Approx(o.bank_refresh));  // believed: only the floor
  CHECK(pf.bank_fresh_share()[1] > 0.99);                     // p(α = 1) ~ 0: everything entered it
  o.bank_mixing = TrackerOptions::BankMixing::Fixed;
  ParticleFilter fixed(synthetic::two_activity_model(0.05), o);
  fixed.reset(2);
  for (Eigen::Index t = 0; t < seq.s.rows(); ++t) fixed.step(seq.s.row(t).transpose(), est);
  CHECK(fixed.bank_fresh_share()[1] == Approx(o.bank_refresh));
}

TEST_CASE("bank: deterministic for a seed, online and offline", "[tracking][bank]") {
  const auto seq = mid_motion_switch(90, 45, 0.05, 8);
  auto model = synthetic::two_activity_model(0.05);
  for (auto mode : {TrackerOptions::Mode::Online, TrackerOptions::Mode::Offline}) {
    TrackerOptions o = bank_options(80);
    o.mode = mode;
    o.bank_mixing = TrackerOptions::BankMixing::Imm;
    CompoundEstimator est(model, o);
    std::vector<FrameEstimate> a, b, c;
    est.estimate_sequence(seq.s, 11, a);
    est.estimate_sequence(seq.s, 11, b);
    est.estimate_sequence(seq.s, 12, c);
    bool differs = false;
    for (std::size_t t = 0; t < a.size(); ++t) {
      CHECK(a[t].activity == b[t].activity);
      CHECK(a[t].confidence == b[t].confidence);  // bit-identical
      CHECK(a[t].latent == b[t].latent);
      CHECK(a[t].pose == b[t].pose);
      differs |= a[t].latent != c[t].latent;
    }
    CHECK(differs);
  }
}

TEST_CASE("bank: a filter whose every particle lost starts again from its prior", "[tracking][bank]") {
  TrackerOptions o = bank_options(80);
  o.bank_refresh = 0;  // no recovery but the restart
  ParticleFilter pf(synthetic::two_activity_model(0.05), o);
  pf.reset(1);
  FrameEstimate est;
  for (int t = 0; t < 10; ++t) pf.step(Eigen::Vector2d(0.5, 0.0), est);
  pf.step(Eigen::Vector2d(1e200, 0.0), est);  // every weight of every filter -inf
  CHECK(est.reinitialised);
  for (int t = 0; t < 10; ++t) pf.step(Eigen::Vector2d(0.0, 0.6), est);
  CHECK(est.activity == 1);
  CHECK(est.latent[0] == Approx(0.6).margin(0.1));
  CHECK(pf.block_size(0) == 40);
  CHECK(pf.block_size(1) == 40);
}

TEST_CASE("bank: options are checked with the key's name", "[tracking][bank]") {
  auto model = synthetic::two_activity_model();
  TrackerOptions o = bank_options();
  o.pose_estimate = TrackerOptions::PoseEstimate::Readout;
  CHECK_THROWS_WITH(ParticleFilter(model, o), Catch::Contains("activity_model = bank") && Catch::Contains("readout"));
  o = bank_options(3);
  CHECK_THROWS_WITH(ParticleFilter(model, o), Catch::Contains("at least 2 per activity"));
  o = bank_options();
  o.bank_refresh = 1.5;
  CHECK_THROWS_WITH(ParticleFilter(model, o), Catch::Contains("bank_refresh"));
  ParameterValues v = bank_options().to_values();
  v.set("bank_mixing", "mixed");
  CHECK_THROWS_WITH(TrackerOptions::from(v), Catch::Contains("bank_mixing") && Catch::Contains("imm"));
  v.set("bank_mixing", "imm");
  CHECK(TrackerOptions::from(v).bank_mixing == TrackerOptions::BankMixing::Imm);
  CHECK(TrackerOptions::from(v).activity_model == TrackerOptions::ActivityModel::Bank);
}
