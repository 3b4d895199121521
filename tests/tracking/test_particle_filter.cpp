#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "manitrack/engine/particle_filter.hpp"
#include "manitrack/sdk/error.hpp"
#include "synthetic.hpp"

using namespace manitrack;
using namespace manitrack::engine;

namespace {

// The tuned tracker of default.ini on the synthetic problem: no smoothness term, residual
// sensor covariance, peak-normalised switching prior.
TrackerOptions tuned() {
  TrackerOptions o;
  o.particles = 200;
  o.sensor_covariance = TrackerOptions::SensorCovariance::Residual;
  o.smoothness_weight = 0;
  o.switch_prior = TrackerOptions::SwitchPrior::PeakNormalised;
  o.switch_floor = 0.01;
  return o;
}

struct Run {
  std::vector<FrameEstimate> frames;
};

Run track(ParticleFilter& pf, const Eigen::MatrixXd& s, std::uint64_t seed) {
  Run run;
  pf.reset(seed);
  FrameEstimate est;
  for (Eigen::Index t = 0; t < s.rows(); ++t) {
    pf.step(s.row(t).transpose(), est);
    run.frames.push_back(est);
  }
  return run;
}

}  // namespace

TEST_CASE("the filter finds a known activity switch within 12 frames", "[tracking]") {
  const int half = 60;
  auto seq = synthetic::two_activity_sequence(half, 0.05, 7);
  ParticleFilter pf(synthetic::two_activity_model(0.05), tuned());
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    Run run = track(pf, seq.s, seed);
    // Frames near the standing pose (x < 0.2, the first/last ~4 frames of each half) are
    // ambiguous by construction; everything else must be classified correctly, and the new
    // activity must be found no later than frame half + 12 (x = 0.59 there).
    int first_right = -1;
    for (int t = half; t < 2 * half; ++t) {
      if (run.frames[t].activity == 1) { first_right = t; break; }
    }
    INFO("seed " << seed << ": first frame classified 'right' = " << first_right);
    REQUIRE(first_right >= half);
    CHECK(first_right <= half + 12);
    for (int t = 0; t < 2 * half; ++t) {
      const double x = std::sin(M_PI * (t % half) / half);
      if (x < 0.6) continue;
      INFO("frame " << t << " x=" << x);
      CHECK(run.frames[t].activity == seq.activity[t]);
      CHECK((run.frames[t].pose - seq.y.row(t).transpose()).norm() < 0.15);
    }
  }
}

TEST_CASE("the literal smoothness term locks the filter onto the first activity", "[tracking]") {
  // docs/method.md "Departures from the paper": with the smoothness term at weight 1 against a tight Σ_y the filter does not
  // leave its manifold. Here Σ_y is made tight (like 60 pose dims against 2 sensors would).
  const int half = 60;
  auto seq = synthetic::two_activity_sequence(half, 0.05, 7);
  auto model = synthetic::two_activity_model(0.05);
  for (auto& m : model->manifolds) m.var_y.setConstant(1e-4);
  TrackerOptions locked = tuned();
  locked.smoothness_weight = 1;
  locked.switch_floor = 0.001;
  TrackerOptions free = tuned();
  free.switch_floor = 0.001;
  ParticleFilter pf_locked(model, locked), pf_free(model, free);
  auto count_right = [&](ParticleFilter& pf) {
    Run run = track(pf, seq.s, 5);
    int n = 0;
    for (int t = half + 15; t < 2 * half - 15; ++t) n += run.frames[t].activity == 1;
    return n;
  };
  const int free_right = count_right(pf_free);
  const int locked_right = count_right(pf_locked);
  INFO("free: " << free_right << " of 30 frames 'right', locked: " << locked_right);
  CHECK(free_right >= 28);
  CHECK(locked_right < free_right);
}

TEST_CASE("the filter is deterministic for a seed", "[tracking]") {
  auto seq = synthetic::two_activity_sequence(40, 0.05, 3);
  ParticleFilter pf(synthetic::two_activity_model(), tuned());
  Run a = track(pf, seq.s, 11), b = track(pf, seq.s, 11), c = track(pf, seq.s, 12);
  bool any_difference = false;
  for (std::size_t t = 0; t < a.frames.size(); ++t) {
    CHECK(a.frames[t].activity == b.frames[t].activity);
    CHECK(a.frames[t].latent == b.frames[t].latent);  // bit-identical
    CHECK(a.frames[t].pose == b.frames[t].pose);
    any_difference |= a.frames[t].latent != c.frames[t].latent;
  }
  CHECK(any_difference);  // another seed gives other particles
}

TEST_CASE("particles stay grouped by activity in contiguous blocks", "[tracking]") {
  auto seq = synthetic::two_activity_sequence(30, 0.05, 3);
  ParticleFilter pf(synthetic::two_activity_model(), tuned());
  pf.reset(4);
  FrameEstimate est;
  int switched = 0;
  for (Eigen::Index t = 0; t < seq.s.rows(); ++t) {
    pf.step(seq.s.row(t).transpose(), est);
    switched += pf.diagnostics().switched;
    REQUIRE(pf.block_start(0) == 0);
    REQUIRE(pf.block_start(1) == pf.block_size(0));
    REQUIRE(pf.block_size(0) + pf.block_size(1) == 200);
    for (int m = 0; m < 2; ++m) {
      for (Eigen::Index i = pf.block_start(m); i < pf.block_start(m) + pf.block_size(m); ++i) {
        REQUIRE(pf.particle_manifolds()[i] == m);
      }
    }
  }
  CHECK(switched > 0);  // the switching path was exercised
}

TEST_CASE("missing sensor values are left out of the sensor term, not zero-filled", "[tracking]") {
  // Track activity 0 up to x = 0.8, then observe s = (NaN, 0). The remaining value 0 fits
  // activity 0 at ANY x; zero-filling the missing one would claim x = 0 instead.
  ParticleFilter pf(synthetic::two_activity_model(0.05), tuned());
  pf.reset(9);
  FrameEstimate est;
  for (int t = 0; t <= 20; ++t) {
    const double x = 0.8 * t / 20.0;
    pf.step(Eigen::Vector2d(x, 0.0), est);
  }
  REQUIRE(est.latent[0] == Approx(0.8).margin(0.1));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int t = 0; t < 5; ++t) pf.step(Eigen::Vector2d(nan, 0.0), est);
  CHECK(est.activity == 0);
  CHECK(est.latent[0] > 0.55);
  CHECK(est.pose.allFinite());
  CHECK_FALSE(est.reinitialised);
  // All values missing: the weights come from the prior alone, the estimate stays finite.
  pf.step(Eigen::Vector2d(nan, nan), est);
  CHECK(est.pose.allFinite());
  CHECK_FALSE(est.reinitialised);
}

TEST_CASE("when every weight vanishes the filter re-initialises and flags the frame", "[tracking]") {
  ParticleFilter pf(synthetic::two_activity_model(), tuned());
  pf.reset(2);
  FrameEstimate est;
  pf.step(Eigen::Vector2d(0.5, 0.0), est);
  CHECK_FALSE(est.reinitialised);
  // (f - 1e200)² overflows to inf for every particle: log weights all -inf.
  pf.step(Eigen::Vector2d(1e200, 0.0), est);
  CHECK(est.reinitialised);
  CHECK(pf.diagnostics().reinitialised);
  CHECK(est.pose.allFinite());
  CHECK(est.activity >= 0);
  pf.step(Eigen::Vector2d(0.5, 0.0), est);
  CHECK_FALSE(est.reinitialised);
}

TEST_CASE("tracker options are validated with the key's name", "[tracking]") {
  auto model = synthetic::two_activity_model();
  TrackerOptions o = tuned();
  o.top_fraction = 0;
  CHECK_THROWS_WITH(ParticleFilter(model, o), Catch::Contains("parameter 'top_fraction' in [tracker]: expected a value in (0, 1], found 0"));
  o = tuned();
  o.particles = 1;
  CHECK_THROWS_WITH(ParticleFilter(model, o), Catch::Contains("particles") && Catch::Contains("2 activities"));
  o = tuned();
  o.switch_floor = 1.5;
  CHECK_THROWS_WITH(ParticleFilter(model, o), Catch::Contains("switch_floor"));
  ParticleFilter pf(model, tuned());
  FrameEstimate est;
  CHECK_THROWS_WITH(pf.step(Eigen::Vector3d(0, 0, 0), est), Catch::Contains("3 values") && Catch::Contains("2 sensor"));
  // Every declared default passes its own check, and from()/to_values() round-trip.
  for (const auto& spec : TrackerOptions::parameters()) CHECK(check_value(spec, spec.default_value).empty());
  TrackerOptions back = TrackerOptions::from(tuned().to_values());
  CHECK(back.sensor_covariance == TrackerOptions::SensorCovariance::Residual);
  CHECK(back.switch_prior == TrackerOptions::SwitchPrior::PeakNormalised);
  CHECK(back.particles == 200);
}

TEST_CASE("the literal switching prior is clamped to a probability", "[tracking]") {
  // A 60-D switching Gaussian peaks near e^100; the clamp must keep p_switch <= 1 so that the
  // filter still runs (every particle at y0 switches).
  auto model = synthetic::two_activity_model();
  for (auto& m : model->manifolds) m.var_y.setConstant(1e-40);  // peak density ~e^90 in 2-D
  TrackerOptions o = tuned();
  o.switch_prior = TrackerOptions::SwitchPrior::Literal;
  ParticleFilter pf(model, o);
  pf.reset(1);
  FrameEstimate est;
  for (int t = 0; t < 10; ++t) pf.step(Eigen::Vector2d(0.0, 0.0), est);
  CHECK(est.pose.allFinite());
  CHECK(pf.diagnostics().switched <= 200);
}

TEST_CASE("a missing sensor value is imputed for the readout by the filter's predictive mean", "[tracking]") {
  // Readout = the observation itself (y = s, no latent input); f_{x->y} of activity 0 is shifted
  // by +10, so the two ways of handling a missing value give different poses: impute reads out
  // (x_hat-ish, 0) from s = (imputed, 0); fallback reports f_{x->y}(x_hat) = (x_hat + 10, 0).
  auto model = synthetic::two_activity_model(0.05);
  for (auto& a : model->manifolds) {
    a.pose_readout = std::make_shared<synthetic::LinearMap>(Eigen::Matrix2d::Identity(), Eigen::RowVector2d::Zero());
  }
  Eigen::MatrixXd shift_map = Eigen::MatrixXd::Zero(1, 2);
  shift_map(0, 0) = 1.0;
  model->manifolds[0].pose_regressor = std::make_shared<synthetic::LinearMap>(shift_map, Eigen::RowVector2d(10.0, 0.0));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto run = [&](TrackerOptions::MissingValues missing) {
    TrackerOptions o = tuned();
    o.pose_estimate = TrackerOptions::PoseEstimate::Readout;
    o.missing_values = missing;
    ParticleFilter pf(model, o);
    pf.reset(9);
    FrameEstimate est;
    for (int t = 0; t <= 20; ++t) {
      pf.step(Eigen::Vector2d(0.8 * t / 20.0, 0.0), est);
      // Complete frames: the readout of s itself, in both modes.
      REQUIRE(est.pose[0] == Approx(0.8 * t / 20.0).margin(1e-12));
    }
    pf.step(Eigen::Vector2d(nan, 0.0), est);
    return est;
  };
  const FrameEstimate imputed = run(TrackerOptions::MissingValues::Impute);
  const FrameEstimate fallback = run(TrackerOptions::MissingValues::Fallback);
  INFO("imputed pose " << imputed.pose.transpose() << ", fallback " << fallback.pose.transpose());
  CHECK(imputed.activity == 0);
  CHECK(imputed.pose[0] == Approx(0.8).margin(0.12));  // the predictive mean of s_0 near x = 0.8
  CHECK(imputed.pose[1] == Approx(0.0).margin(1e-12));  // the observed value is read as is
  CHECK(fallback.pose[0] == Approx(fallback.latent[0] + 10.0).margin(1e-9));
  // Not every particle predicts the same s_0: the imputed value is a weighted mean, not x_hat.
  CHECK(imputed.pose[0] != Approx(imputed.latent[0]).margin(1e-12));
}

TEST_CASE("[tracker] missing_values accepts impute or fallback only", "[tracking]") {
  ParameterValues v = TrackerOptions{}.to_values();
  v.set("missing_values", "zero");
  CHECK_THROWS_WITH(TrackerOptions::from(v), Catch::Contains("missing_values") && Catch::Contains("impute"));
}

TEST_CASE("missing_hold_frames keeps a value's last observation through a short gap only", "[tracking]") {
  auto model = synthetic::two_activity_model(0.05);
  for (auto& a : model->manifolds)
    a.pose_readout = std::make_shared<synthetic::LinearMap>(Eigen::Matrix2d::Identity(), Eigen::RowVector2d::Zero());
  TrackerOptions o = tuned();
  o.pose_estimate = TrackerOptions::PoseEstimate::Readout;
  o.missing_hold_frames = 2;
  ParticleFilter pf(model, o);
  pf.reset(9);
  FrameEstimate est;
  for (int t = 0; t <= 20; ++t) pf.step(Eigen::Vector2d(0.7 * t / 20.0, 0.0), est);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  pf.step(Eigen::Vector2d(nan, 0.0), est);
  CHECK(est.pose[0] == 0.7);  // gap of 1 frame: the last observed value, exactly
  pf.step(Eigen::Vector2d(nan, 0.0), est);
  CHECK(est.pose[0] == 0.7);  // 2 frames
  pf.step(Eigen::Vector2d(nan, 0.0), est);
  CHECK(est.pose[0] != 0.7);  // 3 frames: the filter's predictive mean
  CHECK(est.pose[0] == Approx(0.7).margin(0.15));
  pf.step(Eigen::Vector2d(0.5, 0.0), est);
  CHECK(est.pose[0] == 0.5);
  o.missing_hold_frames = -1;
  CHECK_THROWS_WITH(ParticleFilter(model, o), Catch::Contains("missing_hold_frames"));
}

// switch_grid on 3-D manifolds (issue 14): a G x G x G table of the switching distance, filled
// as the particles reach its cells. The same contract as the 2-D table (tests/model, "the
// tabulated switching prior tracks like the exact one"): close to the exact distance inside the
// box, and tracking that agrees with the exact switching prior.
TEST_CASE("the 3-D switch_grid table interpolates the exact switching distance", "[tracking]") {
  auto model = synthetic::three_d_model();
  TrackerOptions exact_o = tuned(), table_o = tuned();
  exact_o.switch_grid = 0;
  table_o.switch_grid = 64;
  ParticleFilter exact(model, exact_o), table(model, table_o);
  CHECK_FALSE(exact.switching_tabulated(0));
  REQUIRE(table.switching_tabulated(0));
  REQUIRE(table.switching_tabulated(1));
  std::mt19937_64 rng(9);
  for (int m = 0; m < 2; ++m) {
    const auto& train = model->manifolds[m].latent_train;
    const Eigen::RowVector3d lo = train.colwise().minCoeff(), hi = train.colwise().maxCoeff();
    std::uniform_real_distribution<double> u(0, 1);
    double max_err = 0, max_d = 0;
    for (int k = 0; k < 2000; ++k) {
      Eigen::RowVector3d x;
      for (int j = 0; j < 3; ++j) x[j] = lo[j] + u(rng) * (hi[j] - lo[j]);
      const double d = exact.switching_distance(m, x);
      max_err = std::max(max_err, std::abs(table.switching_distance(m, x) - d));
      max_d = std::max(max_d, d);
    }
    INFO("manifold " << m << ": max |table - exact| " << max_err << " of distances up to " << max_d);
    CHECK(max_d > 10);  // the distance varies over the box: the test can fail
    CHECK(max_err < 2e-3 * max_d);
    // A coarse table is measurably worse: the tolerance above is not vacuous.
    TrackerOptions coarse_o = tuned();
    coarse_o.switch_grid = 3;
    ParticleFilter coarse(model, coarse_o);
    double coarse_err = 0;
    for (int k = 0; k < 200; ++k) {
      Eigen::RowVector3d x;
      for (int j = 0; j < 3; ++j) x[j] = lo[j] + u(rng) * (hi[j] - lo[j]);
      coarse_err = std::max(coarse_err, std::abs(coarse.switching_distance(m, x) - exact.switching_distance(m, x)));
    }
    CHECK(coarse_err > 10 * max_err);
    // Outside the box the table is clamped to its face, like the 2-D one.
    const Eigen::RowVector3d inside(0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), hi[2] + 0.1 * (hi[2] - lo[2]));
    const Eigen::RowVector3d outside = inside + Eigen::RowVector3d(0, 0, 5);
    CHECK(table.switching_distance(m, outside) == table.switching_distance(m, inside));
  }
  CHECK_THROWS_WITH(table.switching_distance(0, Eigen::RowVector2d(0, 0)), Catch::Contains("d_x = 3"));
}

TEST_CASE("the 3-D switch_grid table tracks like the exact switching prior", "[tracking]") {
  const int half = 60;
  auto seq = synthetic::three_d_sequence(half, 0.05, 7);
  auto model = synthetic::three_d_model();
  TrackerOptions exact_o = tuned(), table_o = tuned();
  exact_o.switch_grid = 0;
  table_o.switch_grid = 64;
  ParticleFilter exact(model, exact_o), table(model, table_o);
  int agree = 0, correct_exact = 0, correct_table = 0, frames = 0, decisive = 0;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const Run a = track(exact, seq.s, seed), b = track(table, seq.s, seed);
    for (int t = 0; t < 2 * half; ++t, ++frames) {
      agree += a.frames[t].activity == b.frames[t].activity;
      if (std::sin(M_PI * (t % half) / half) < 0.6) continue;  // near the shared standing pose
      ++decisive;
      correct_exact += a.frames[t].activity == seq.activity[t];
      correct_table += b.frames[t].activity == seq.activity[t];
    }
  }
  INFO("agree " << agree << "/" << frames << ", correct of " << decisive << ": exact " << correct_exact
                 << ", tabulated " << correct_table);
  CHECK(agree >= 0.95 * frames);
  CHECK(correct_exact >= 0.9 * decisive);  // the problem is trackable, so agreeing is not trivial
  CHECK(correct_table >= correct_exact - 5);
}

TEST_CASE("a 3-D table filled lazily gives the filter's results whatever it held before", "[tracking]") {
  // The second run of one filter finds the nodes the first evaluated; a new filter starts empty.
  // Each node's value does not depend on when it was evaluated, so the runs are bit-identical.
  auto seq = synthetic::three_d_sequence(40, 0.05, 3);
  auto model = synthetic::three_d_model();
  TrackerOptions o = tuned();
  o.switch_grid = 64;
  ParticleFilter used(model, o);
  track(used, seq.s, 21);
  ParticleFilter fresh(model, o);
  const Run a = track(used, seq.s, 11), b = track(fresh, seq.s, 11);
  for (std::size_t t = 0; t < a.frames.size(); ++t) {
    CHECK(a.frames[t].activity == b.frames[t].activity);
    CHECK(a.frames[t].latent == b.frames[t].latent);
    CHECK(a.frames[t].pose == b.frames[t].pose);
  }
}

TEST_CASE("switch_grid on a 3-D manifold is bounded in memory", "[tracking]") {
  auto model = synthetic::three_d_model();
  TrackerOptions o = tuned();
  o.switch_grid = 128;  // 16 MiB a manifold: accepted
  CHECK_NOTHROW(ParticleFilter(model, o));
  o.switch_grid = 129;
  CHECK_THROWS_WITH(ParticleFilter(model, o), Catch::Contains("[tracker] switch_grid") && Catch::Contains("d_x = 3") &&
                                                  Catch::Contains("at most 128"));
  // Manifolds of other dimensions keep the range [2, 4096].
  o.switch_grid = 1000;
  CHECK_NOTHROW(ParticleFilter(synthetic::two_activity_model(), o));
}
