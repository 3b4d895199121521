#include <catch2/catch.hpp>

#include <algorithm>

#include <filesystem>
#include <fstream>
#include <set>

#include "helpers.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/data/metrics.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack::data;
using Catch::Matchers::Contains;

TEST_CASE("Splits and folds are listed by name", "[data][dataset]") {
  CHECK(list_splits().size() == 6);
  const auto inner_style = list_folds("bandai-10/inner-style");
  CHECK(inner_style.size() == 42);  // S != T of 7 styles
  CHECK(std::find(inner_style.begin(), inner_style.end(), "bandai-10/inner-style-normal.elderly") != inner_style.end());
  const auto inner = list_folds("bandai-10/inner");
  CHECK(inner.size() == 30);  // K != J in 1..6
  CHECK(std::find(inner.begin(), inner.end(), "bandai-10/inner-6.5") != inner.end());
  CHECK(std::find(inner.begin(), inner.end(), "bandai-10/inner-6.6") == inner.end());
  const auto take = list_folds("bandai-10/take");
  REQUIRE(take.size() == 6);
  CHECK(take.front() == "bandai-10/take-1");
  CHECK(take.back() == "bandai-10/take-6");
  CHECK(list_folds("bandai-10/style").size() == 7);
  CHECK(list_folds("bandai-d1/style").size() == 15);
  CHECK(list_folds("cmu-walk/subject").front() == "cmu-walk/subject-02");
  CHECK_THROWS_WITH(list_folds("bandai-11/take"), Contains("known splits"));
  CHECK_THROWS_WITH(load_fold("bandai-10/take-9"), Contains("take-6"));
  CHECK_THROWS_WITH(load_fold("nonsense"), Contains("bandai-10/take-6"));
}

TEST_CASE("Manifest: header, relative paths, frame ranges, errors", "[data][dataset]") {
  const auto dir = std::filesystem::temp_directory_path() / "manitrack_test_manifest";
  std::filesystem::create_directories(dir);
  {
    std::ofstream(dir / "chain.bvh") << test_data::chain_bvh("\n");
    std::ofstream(dir / "m.csv") << "file,subject,activity,take,first,last\nchain.bvh,s1,wave,01,1,2\n";
    std::ofstream(dir / "bad.csv") << "file,subject,activity\nchain.bvh,s1,wave\n";
    std::ofstream(dir / "bad2.csv") << "file,subject,activity,take,first,last\nchain.bvh,s1,wave,01,x,2\n";
  }
  const auto e = read_manifest((dir / "m.csv").string());
  REQUIRE(e.size() == 1);
  CHECK(e[0].first == 1);
  CHECK(e[0].last == 2);
  CHECK(e[0].file == (dir / "chain.bvh").string());
  LoadOptions lo;
  lo.fps = 0;  // keep the file's rate
  lo.mm_per_unit = 10;
  const auto files = load_manifest((dir / "m.csv").string(), lo);
  REQUIRE(files.size() == 1);
  CHECK(files[0].activity == "wave");
  CHECK(files[0].subject == "s1");
  CHECK(files[0].motion.frames() == 2);
  CHECK_THROWS_WITH(read_manifest((dir / "bad.csv").string()), Contains("bad.csv:1:1:") && Contains("file,subject,activity,take"));
  CHECK_THROWS_WITH(read_manifest((dir / "bad2.csv").string()), Contains("bad2.csv:2:5:"));
  // An unknown skeleton without a unit factor is an error, not a guess.
  CHECK_THROWS_WITH(load_motion_file((dir / "chain.bvh").string()), Contains("unknown skeleton"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("Data root: $MANITRACK_DATA wins and a missing one names both places", "[data][dataset]") {
  const char* old = std::getenv("MANITRACK_DATA");
  const std::string saved = old ? old : "";
  setenv("MANITRACK_DATA", "/nonexistent/manitrack-data", 1);
  CHECK_THROWS_WITH(data_root(), Contains("/nonexistent/manitrack-data"));
  if (old) setenv("MANITRACK_DATA", saved.c_str(), 1); else unsetenv("MANITRACK_DATA");
}

TEST_CASE("bandai-10/inner-6.5: take 6 left out, take 5 tested, takes 1-4 trained", "[data][dataset][real]") {
  const std::string root = test_data::real_data_root();
  if (root.empty()) {
    WARN("real data not found: skipped");
    return;
  }
  FoldOptions o;
  o.root = root;
  o.frame_step = 3;  // quick
  const Fold f = load_fold("bandai-10/inner-6.5", o);
  CHECK(f.train.size() == 280);
  for (const Recording& r : f.train) {
    CHECK(r.take != "006");
    CHECK(r.take != "005");
  }
  REQUIRE(f.test.size() == 7);
  for (const TestSequence& t : f.test)
    for (const std::string& part : t.parts) CHECK(part.find("_005") != std::string::npos);
}

TEST_CASE("bandai-10/inner-style-normal.elderly: normal left out, elderly tested, five styles trained", "[data][dataset][real]") {
  const std::string root = test_data::real_data_root();
  if (root.empty()) {
    WARN("real data not found: skipped");
    return;
  }
  FoldOptions o;
  o.root = root;
  o.frame_step = 3;  // quick
  const Fold f = load_fold("bandai-10/inner-style-normal.elderly", o);
  CHECK(f.train.size() == 300);
  for (const Recording& r : f.train) {
    CHECK(r.subject != "normal");
    CHECK(r.subject != "elderly");
  }
  REQUIRE(f.test.size() == 6);
  for (const TestSequence& t : f.test)
    for (const std::string& part : t.parts) CHECK(part.find("_elderly_") != std::string::npos);
}

TEST_CASE("bandai-10/take-6: 350 train recordings, 7 test sequences of 10 activities", "[data][dataset][real]") {
  const std::string root = test_data::real_data_root();
  if (root.empty()) {
    WARN("real data not found: skipped");
    return;
  }
  FoldOptions o;
  o.root = root;
  o.frame_step = 3;  // quick
  o.noise.enabled = true;
  const Fold f = load_fold("bandai-10/take-6", o);
  CHECK(f.activities.size() == 10);
  CHECK(f.train.size() == 350);
  REQUIRE(f.test.size() == 7);
  for (const Recording& r : f.train) CHECK(r.take != "006");
  std::set<std::string> styles;
  for (const TestSequence& t : f.test) {
    CHECK(t.parts.size() == 10);
    std::set<int> acts(t.activity.begin(), t.activity.end());
    CHECK(acts.size() == 10);
    CHECK(t.activity.size() == static_cast<std::size_t>(t.frames.poses.rows()));
    CHECK(t.frames.sensors.rows() == t.frames.poses.rows());
    CHECK(t.frames.sensors.cols() == 12);
    for (const auto& p : t.parts) CHECK_THAT(p, Contains("_006"));
    // Labels switch exactly at the part starts.
    for (std::size_t k = 1; k < t.starts.size(); ++k) CHECK(t.activity[t.starts[k]] != t.activity[t.starts[k] - 1]);
    styles.insert(t.frames.subject);
  }
  CHECK(styles.size() == 7);
  // Same options, same fold (seeded order and noise).
  const Fold g = load_fold("bandai-10/take-6", o);
  CHECK(g.test[3].parts == f.test[3].parts);
  CHECK((g.test[3].frames.sensors.array() == f.test[3].frames.sensors.array()).all());
  // Another order seed shuffles differently (for at least one sequence).
  o.order_seed = 2;
  const Fold h = load_fold("bandai-10/take-6", o);
  bool differs = false;
  for (std::size_t i = 0; i < 7; ++i) differs |= h.test[i].parts != f.test[i].parts;
  CHECK(differs);
  // Train and test share one body model; the truth decodes to itself.
  CHECK(f.test[0].frames.body == f.train[0].body);
  CHECK(position_error_mm_from_pose(*f.train[0].body, f.test[0].frames.poses, f.test[0].frames.joint_positions).maxCoeff() < 1e-3);
}

TEST_CASE("cmu-walk/subject-07: 120 fps resampled to 30, leave-one-subject-out", "[data][dataset][real]") {
  const std::string root = test_data::real_data_root();
  if (root.empty()) {
    WARN("real data not found: skipped");
    return;
  }
  FoldOptions o;
  o.root = root;
  o.observation = Observation::Gravity;
  const Fold f = load_fold("cmu-walk/subject-07", o);
  REQUIRE(f.test.size() == 1);
  CHECK(f.test[0].parts.size() == 12);
  CHECK(f.test[0].frames.fps == Approx(30.0));
  CHECK(f.test[0].frames.sensors.cols() == 18);
  for (const Recording& r : f.train) {
    CHECK(r.subject != "07");
    CHECK(r.activity == "walk");
  }
  CHECK(f.train.front().body->joint_count() == 17);
}
