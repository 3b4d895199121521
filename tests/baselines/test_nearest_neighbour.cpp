#include <catch2/catch.hpp>

#include <cmath>

#include "manitrack/baselines/baselines.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack;
using baselines::NearestNeighbour;

namespace {

// Two activities, 2 sensor values, 3 pose values. Recording 0 (activity "a") has frames
// at sensors (0,0) and (10,0); recording 1 ("b") at (0,10) and (10,10) and one frame with a
// dropout that must not be indexed.
engine::TrainingSet toy_set() {
  engine::TrainingSet set;
  set.activities = {"a", "b"};
  set.sensor_columns = {"s.pitch", "s.roll"};
  data::Recording r0, r1;
  r0.name = "a_001";
  r0.sensors.resize(2, 2);
  r0.sensors << 0, 0, 10, 0;
  r0.poses.resize(2, 3);
  r0.poses << 1, 1, 1, 2, 2, 2;
  r1.name = "b_001";
  r1.sensors.resize(3, 2);
  r1.sensors << 0, 10, 10, 10, std::nan(""), 5;
  r1.poses.resize(3, 3);
  r1.poses << 3, 3, 3, 4, 4, 4, 5, 5, 5;
  set.recordings = {r0, r1};
  set.activity_of = {0, 1};
  return set;
}

}  // namespace

TEST_CASE("nearest_neighbour returns the closest training frame's pose and activity") {
  auto nn = NearestNeighbour::train(toy_set());
  REQUIRE(nn->index().points().rows() == 4);  // the dropout frame is not indexed
  engine::FrameEstimate est;
  nn->step(Eigen::Vector2d(9, 8), est);
  CHECK(est.activity == 1);
  CHECK(est.pose == Eigen::Vector3d(4, 4, 4));
  CHECK(est.latent.size() == 0);
  nn->step(Eigen::Vector2d(1, 2), est);
  CHECK(est.activity == 0);
  CHECK(est.pose == Eigen::Vector3d(1, 1, 1));
}

TEST_CASE("nearest_neighbour leaves a missing value out of the distance instead of reading it as 0") {
  // Frames A = (0, 100) of "a" and B = (5, 0) of "b". Query (1, NaN): on pitch alone A is
  // nearest (1 vs 4); reading the missing roll as 0 would pick B (distance 4 vs ~100).
  engine::TrainingSet set = toy_set();
  set.recordings[0].sensors << 0, 100, 0, 100;
  set.recordings[1].sensors << 5, 0, 5, 0, std::nan(""), 5;
  auto nn = NearestNeighbour::train(set);
  engine::FrameEstimate est;
  nn->step(Eigen::Vector2d(1, std::nan("")), est);
  CHECK(est.activity == 0);
  nn->step(Eigen::Vector2d(1, 0), est);  // the same query with a real 0 roll
  CHECK(est.activity == 1);
  nn->step(Eigen::Vector2d(std::nan(""), 6), est);  // roll alone: B (6) beats A (94)
  CHECK(est.activity == 1);
  CHECK(est.pose[0] != 5);  // never the unindexed dropout frame
  nn->step(Eigen::Vector2d(std::nan(""), std::nan("")), est);
  CHECK(est.activity == -1);
  CHECK(est.pose.hasNaN());
}

TEST_CASE("nearest_neighbour state round trip gives identical estimates") {
  auto nn = NearestNeighbour::train(toy_set());
  StateArchive archive;
  nn->save(archive);
  auto loaded = NearestNeighbour::load(archive);
  REQUIRE(loaded->activities() == nn->activities());
  REQUIRE(loaded->sensor_columns() == std::vector<std::string>{"s.pitch", "s.roll"});
  for (const Eigen::Vector2d q : {Eigen::Vector2d(3, 7), Eigen::Vector2d(-4, 1), Eigen::Vector2d(12, 12)}) {
    engine::FrameEstimate a, b;
    nn->step(q, a);
    loaded->step(q, b);
    CHECK(a.activity == b.activity);
    CHECK(a.pose == b.pose);
  }
  StateArchive wrong = archive;
  wrong.state_version = 99;
  REQUIRE_THROWS_AS(NearestNeighbour::load(wrong), Error);
  StateArchive corrupt = archive;
  corrupt.put("activity_of_row", Eigen::MatrixXd::Constant(4, 1, 7.0));
  REQUIRE_THROWS_WITH(NearestNeighbour::load(corrupt), Catch::Contains("corrupt"));
}

TEST_CASE("nearest_neighbour rejects a sensor frame of the wrong size") {
  auto nn = NearestNeighbour::train(toy_set());
  engine::FrameEstimate est;
  REQUIRE_THROWS_WITH(nn->step(Eigen::Vector3d(1, 2, 3), est), Catch::Contains("trained on 2"));
}

TEST_CASE("nearest_neighbour is in the method table") {
  baselines::register_baseline_methods();
  REQUIRE(engine::find_method("nearest_neighbour").name == "nearest_neighbour");
  REQUIRE(engine::find_method("direct_regression").name == "direct_regression");
}
