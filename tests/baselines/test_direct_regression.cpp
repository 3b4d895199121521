// direct_regression through the real plugin registry (build/lib/manitrack/plugins/libnadaraya_watson.so).
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <sstream>

#include "manitrack/baselines/baselines.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/registry.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack;
using baselines::DirectRegression;

namespace {

const engine::PluginRegistry& registry() {
  static const engine::PluginRegistry r([] {
    engine::PluginRegistry::Options o;
    o.use_environment = false;
    o.use_install_prefix = false;
    return o;
  }());
  return r;
}

// One activity per half of a smooth 2-D sensor -> 3-D pose map, 400 frames.
engine::TrainingSet smooth_set() {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  engine::TrainingSet set;
  set.activities = {"left", "right"};
  for (int a = 0; a < 2; ++a) {
    data::Recording r;
    r.name = set.activities[a];
    r.sensors.resize(200, 2);
    r.poses.resize(200, 3);
    for (int t = 0; t < 200; ++t) {
      const double x = a == 0 ? -std::abs(u(rng)) : std::abs(u(rng)), y = u(rng);
      r.sensors.row(t) << x, y;
      r.poses.row(t) << std::sin(x), std::cos(y), x * y;
    }
    set.recordings.push_back(r);
    set.activity_of.push_back(a);
  }
  return set;
}

}  // namespace

TEST_CASE("direct_regression regresses the pose and takes the nearest frame's activity") {
  if (!registry().has("nadaraya_watson")) FAIL("nadaraya_watson plugin not built: " << registry().report());
  DirectRegression::RegressorChoice choice;
  choice.parameters["evaluation"] = "exact";
  auto dr = DirectRegression::train(smooth_set(), choice, registry());
  engine::FrameEstimate est;
  dr->step(Eigen::Vector2d(0.5, 0.2), est);
  CHECK(est.activity == 1);
  REQUIRE(est.pose.size() == 3);
  // A smooth map learnt from 400 samples: close to the truth, not just a lookup of one row.
  CHECK(est.pose[0] == Approx(std::sin(0.5)).margin(0.05));
  CHECK(est.pose[1] == Approx(std::cos(0.2)).margin(0.05));
  CHECK(est.pose[2] == Approx(0.1).margin(0.05));
  // Same as calling the fitted regressor directly.
  Eigen::MatrixXd q(1, 2);
  q << 0.5, 0.2;
  CHECK((dr->regressor().predict(q).row(0).transpose() - est.pose).norm() == 0.0);

  // A missing value: regressed from the other coordinate only (pose[0] depends on x alone).
  dr->step(Eigen::Vector2d(-0.6, std::nan("")), est);
  CHECK(est.activity == 0);
  CHECK(est.pose[0] == Approx(std::sin(-0.6)).margin(0.05));
  CHECK(est.pose.allFinite());
}

TEST_CASE("direct_regression state round trip through the registry gives identical poses") {
  if (!registry().has("nadaraya_watson")) FAIL("nadaraya_watson plugin not built");
  auto dr = DirectRegression::train(smooth_set(), {}, registry());
  StateArchive archive;
  dr->save(archive);
  auto loaded = DirectRegression::load(archive, registry());
  for (const Eigen::Vector2d q : {Eigen::Vector2d(0.1, -0.3), Eigen::Vector2d(-0.9, 0.9)}) {
    engine::FrameEstimate a, b;
    dr->step(q, a);
    loaded->step(q, b);
    CHECK(a.activity == b.activity);
    CHECK(a.pose == b.pose);
  }
  archive.put("regressor_plugin", std::string("no_such_regressor"));
  REQUIRE_THROWS_WITH(DirectRegression::load(archive, registry()), Catch::Contains("no_such_regressor"));
}

TEST_CASE("direct_regression passes a bad regressor parameter on as a clear error") {
  if (!registry().has("nadaraya_watson")) FAIL("nadaraya_watson plugin not built");
  DirectRegression::RegressorChoice choice;
  choice.parameters["bandwith_rule"] = "loo";
  REQUIRE_THROWS_WITH(DirectRegression::train(smooth_set(), choice, registry()), Catch::Contains("bandwith_rule"));
}

TEST_CASE("direct_regression fits on repeated sensor vectors (clean sensors hold frames)") {
  if (!registry().has("nadaraya_watson")) FAIL("nadaraya_watson plugin not built");
  engine::TrainingSet set = smooth_set();
  // Repeat a sensor vector exactly, as a held mocap frame does; LOO must not collapse.
  set.recordings[0].sensors.row(5) = set.recordings[0].sensors.row(4);
  set.recordings[1].sensors.row(7) = set.recordings[0].sensors.row(4);
  std::ostringstream log;
  auto dr = DirectRegression::train(set, {}, registry(), &log);
  CHECK(log.str().find("2 repeated sensor vectors left out") != std::string::npos);
  engine::FrameEstimate est;
  dr->step(Eigen::Vector2d(0.5, 0.2), est);
  CHECK(est.pose[0] == Approx(std::sin(0.5)).margin(0.05));
  // The same repetition seen through a dropout pattern (only the first coordinate).
  dr->step(Eigen::Vector2d(0.5, std::nan("")), est);
  CHECK(est.pose[0] == Approx(std::sin(0.5)).margin(0.05));
}

TEST_CASE("direct_regression declares its [direct_regression] section for validation", "[baselines]") {
  baselines::register_baseline_methods();
  const engine::MethodEntry& method = engine::find_method("direct_regression");
  REQUIRE(method.sections);
  auto sections_for = [&](const engine::Config& config) {
    std::vector<engine::SectionSpec> sections;
    method.sections(config, registry(), sections);
    return sections;
  };
  CHECK(sections_for(engine::Config::from_string("", "empty.ini")).empty());  // only when present

  const engine::Config good =
      engine::Config::from_string("[direct_regression]\nloo_exclude_window = 10\nactivity = nearest\n", "dr.ini");
  const auto sections = sections_for(good);
  REQUIRE(sections.size() == 1);
  CHECK_NOTHROW(engine::validate(good, registry(), sections));

  const engine::Config typo = engine::Config::from_string("[direct_regression]\nloo_exclude_windw = 10\n", "dr.ini");
  CHECK_THROWS_WITH(engine::validate(typo, registry(), sections_for(typo)),
                    Catch::Contains("dr.ini:2: unknown key 'loo_exclude_windw' in [direct_regression]; did you mean "
                                    "'loo_exclude_window'?"));
}
