// Aggregation on hand-made estimates: every expected number below is worked out by hand
// from the seven frames of `hand_made()` (see the comments beside them).
#include <catch2/catch.hpp>

#include "manitrack/evaluation/scoreboard.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack::evaluation;

namespace {

const std::vector<std::string> kActivities = {"clap", "walk", "walk-turn-left"};

//  frame  true  estimated  e_ang  e_dist  idle
//    0     0       0         1      10     yes
//    1     0       1         2      20
//    2     0       0         3      30
//    3     1       2         4      40
//    4     1       1         5      50
//    5     2       1         6      60
//    6     2      -1         7      70     yes
FrameScores hand_made() {
  FrameScores f;
  f.true_activity = {0, 0, 0, 1, 1, 2, 2};
  f.estimated_activity = {0, 1, 0, 2, 1, 1, -1};
  f.e_ang = Eigen::VectorXd::LinSpaced(7, 1, 7);
  f.e_dist = 10 * f.e_ang;
  f.idle = {1, 0, 0, 0, 0, 0, 1};
  f.reinitialised = 2;
  f.seconds = 0.5;
  return f;
}

Scoreboard board() {
  return Scoreboard(kActivities, ClassGroups::from(kActivities, default_merged_groups()));
}

}  // namespace

TEST_CASE("merged classes join only the listed activities that are present") {
  const ClassGroups g = ClassGroups::from(kActivities, default_merged_groups());
  REQUIRE(g.class_of == std::vector<int>{0, 1, 1});
  REQUIRE(g.class_names == std::vector<std::string>{"clap", "walk+walk-turn-left"});
  // A group with a single present member merges nothing.
  const ClassGroups lone = ClassGroups::from({"clap", "walk"}, default_merged_groups());
  REQUIRE(lone.class_of == std::vector<int>{0, 1});
  REQUIRE_THROWS_AS(ClassGroups::from(kActivities, {{"clap", "walk"}, {"walk", "walk-turn-left"}}),
                    manitrack::Error);
}

TEST_CASE("per-activity Table 1 rows and rates from hand-made estimates") {
  Scoreboard b = board();
  b.add(hand_made());
  const auto rows = b.per_activity();
  REQUIRE(rows.size() == 3);
  // clap: frames 0-2, e_ang (1+2+3)/3, non-idle frames 1-2 of which frame 2 is right.
  CHECK(rows[0].frames == 3);
  CHECK(rows[0].nonidle_frames == 2);
  CHECK(rows[0].e_ang == Approx(2.0));
  CHECK(rows[0].e_dist == Approx(20.0));
  CHECK(rows[0].class_all == Approx(2.0 / 3));
  CHECK(rows[0].class_nonidle == Approx(0.5));
  CHECK(rows[0].merged_nonidle == Approx(0.5));
  // walk: frames 3-4; frame 3 says walk-turn-left, which is right once merged.
  CHECK(rows[1].e_ang == Approx(4.5));
  CHECK(rows[1].class_nonidle == Approx(0.5));
  CHECK(rows[1].merged_nonidle == Approx(1.0));
  // walk-turn-left: frame 5 says walk (right when merged), frame 6 says nothing (idle).
  CHECK(rows[2].e_dist == Approx(65.0));
  CHECK(rows[2].class_all == Approx(0.0));
  CHECK(rows[2].merged_all == Approx(0.5));
  CHECK(rows[2].merged_nonidle == Approx(1.0));

  const Summary s = b.summary();
  CHECK(s.frames == 7);
  CHECK(s.nonidle_frames == 5);
  CHECK(s.e_ang == Approx(4.0));                       // (1+...+7)/7
  CHECK(s.e_dist == Approx(40.0));
  CHECK(s.e_ang_activity_mean == Approx(13.0 / 3));    // (2 + 4.5 + 6.5)/3
  CHECK(s.e_dist_activity_mean == Approx(130.0 / 3));
  CHECK(s.class_all == Approx(3.0 / 7));               // frames 0, 2, 4
  CHECK(s.class_nonidle == Approx(2.0 / 5));           // frames 2, 4
  CHECK(s.merged_all == Approx(5.0 / 7));              // frames 0, 2, 3, 4, 5
  CHECK(s.merged_nonidle == Approx(4.0 / 5));          // frames 2, 3, 4, 5
  CHECK(s.reinitialised == 2);
  CHECK(s.frames_per_second == Approx(14.0));
}

TEST_CASE("confusion matrices count true x estimated with a column for no estimate") {
  Scoreboard b = board();
  b.add(hand_made());
  CountMatrix nonidle(3, 4);
  nonidle << 1, 1, 0, 0,  //
      0, 1, 1, 0,         //
      0, 1, 0, 0;
  CHECK(b.confusion_nonidle() == nonidle);
  CountMatrix all(3, 4);
  all << 2, 1, 0, 0,  //
      0, 1, 1, 0,     //
      0, 1, 0, 1;
  CHECK(b.confusion_all() == all);
  CountMatrix merged(2, 3);
  merged << 1, 1, 0,  //
      0, 3, 0;
  CHECK(b.merged_confusion_nonidle() == merged);
}

TEST_CASE("folds add up frame-weighted, not as a mean of fold means") {
  Scoreboard fold1 = board();
  fold1.add(hand_made());
  FrameScores one;
  one.true_activity = {0};
  one.estimated_activity = {0};
  one.e_ang = Eigen::VectorXd::Constant(1, 10.0);
  one.e_dist = Eigen::VectorXd::Constant(1, 100.0);
  one.idle = {0};
  Scoreboard fold2 = board();
  fold2.add(one);
  Scoreboard total = board();
  total.add(fold1);
  total.add(fold2);
  const Summary s = total.summary();
  CHECK(s.frames == 8);
  CHECK(s.e_ang == Approx(38.0 / 8));  // not (4 + 10) / 2
  CHECK(s.class_nonidle == Approx(3.0 / 6));
  CHECK(total.per_activity()[0].e_ang == Approx(16.0 / 4));
  CHECK(total.confusion_nonidle()(0, 0) == 2);
}

TEST_CASE("an activity without test frames is reported as NaN and left out of the activity mean") {
  Scoreboard b = board();
  FrameScores f = hand_made();
  f.true_activity = {0, 0, 0, 1, 1, 1, 1};
  b.add(f);
  const auto rows = b.per_activity();
  CHECK(rows[2].frames == 0);
  CHECK(std::isnan(rows[2].e_ang));
  CHECK(std::isnan(rows[2].class_nonidle));
  CHECK(b.summary().e_ang_activity_mean == Approx((2.0 + 5.5) / 2));
}

TEST_CASE("bad per-frame scores are rejected with the frame named") {
  Scoreboard b = board();
  FrameScores f = hand_made();
  f.idle.pop_back();
  REQUIRE_THROWS_WITH(b.add(f), Catch::Contains("idle 6"));
  f = hand_made();
  f.estimated_activity[3] = 3;
  REQUIRE_THROWS_WITH(b.add(f), Catch::Contains("frame 3"));
  f = hand_made();
  f.e_dist[4] = std::nan("");
  REQUIRE_THROWS_WITH(b.add(f), Catch::Contains("frame 4"));
  Scoreboard other({"clap"}, ClassGroups::from({"clap"}, {}));
  REQUIRE_THROWS_AS(b.add(other), manitrack::Error);
}
