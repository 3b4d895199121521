// manitrack-evaluate end to end on a subsampled real fold (every 10th frame of bandai-10
// take 6): two baseline columns, one with its own override; the output files parse; bad
// --methods items fail with a clear message and write nothing. Skipped without the data.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include <filesystem>

#include "manitrack/data/dataset.hpp"
#include "manitrack/sdk/error.hpp"

namespace fs = std::filesystem;

namespace {

bool have_data() {
  try {
    manitrack::data::data_root();
    return true;
  } catch (const manitrack::Error&) {
    return false;
  }
}

int run(const std::string& args, const fs::path& log) {
  const std::string app = std::string(MANITRACK_BINARY_DIR) + "/bin/manitrack-evaluate";
  return std::system((app + " " + args + " > " + log.string() + " 2>&1").c_str());
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p.string());
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

TEST_CASE("manitrack-evaluate writes a parseable report for several columns") {
  if (!have_data()) {
    WARN("bandai-10 data not found (set MANITRACK_DATA); skipped");
    return;
  }
  const fs::path dir = fs::temp_directory_path() / ("manitrack-evaluate-" + std::to_string(::getpid()) + "-" + std::to_string(__LINE__));
  const fs::path log = dir.string() + ".log";
  const int rc = run("--split bandai-10/take-6 --set data.frame_step=10 --noise on "
                     "--methods nearest_neighbour,nearest_neighbour[data.noise_seed=2] --out " + dir.string(),
                     log);
  INFO(slurp(log));
  REQUIRE(rc == 0);
  const std::string check = std::string("/usr/bin/python3 -c \"import json,sys; r=json.load(open('") +
                            (dir / "report.json").string() +
                            "')); m=r['methods']; assert len(m)==2 and m[1]['label']=='nearest_neighbour[data.noise_seed=2]';"
                            " s=m[0]['summary']; assert s['frames']>500 and 2<s['e_ang_deg']<10, s\"";
  CHECK(std::system(check.c_str()) == 0);
  CHECK(slurp(dir / "table.md").find("## Table 1 per activity") != std::string::npos);
  CHECK(slurp(log).find("nearest_neighbour") != std::string::npos);
  fs::remove_all(dir);
  fs::remove(log);
}

TEST_CASE("manitrack-evaluate refuses an unknown method and writes nothing") {
  const fs::path dir = fs::temp_directory_path() / ("manitrack-evaluate-" + std::to_string(::getpid()) + "-" + std::to_string(__LINE__));
  const fs::path log = dir.string() + ".log";
  CHECK(run("--split bandai-10/take-6 --methods nearest_neighbor --out " + dir.string(), log) != 0);
  const std::string text = slurp(log);
  CHECK(text.find("'nearest_neighbor' is neither a config") != std::string::npos);
  CHECK(text.find("nearest_neighbour") != std::string::npos);  // the list of methods
  CHECK(!fs::exists(dir));
  CHECK(run("--split bandai-10/take-6 --methods \"paper[tracker.particles=5\" --out " + dir.string(), log) != 0);
  CHECK(slurp(log).find("unbalanced") != std::string::npos);
  CHECK(!fs::exists(dir));
  fs::remove(log);
}

TEST_CASE("manitrack-evaluate --dropouts adds one column per item and method, with missing data costing") {
  if (!have_data()) {
    WARN("bandai-10 data not found (set MANITRACK_DATA); skipped");
    return;
  }
  const fs::path dir = fs::temp_directory_path() / ("manitrack-evaluate-" + std::to_string(::getpid()) + "-" + std::to_string(__LINE__));
  const fs::path log = dir.string() + ".log";
  const int rc = run("--split bandai-10/take-6 --set data.frame_step=10 --noise on --methods nearest_neighbour "
                     "--dropouts cells:0.3,sensor:left_shin+right_shin --out " + dir.string(),
                     log);
  INFO(slurp(log));
  REQUIRE(rc == 0);
  // Columns: the plain one, then one per dropout item; losing data costs accuracy.
  const std::string check = std::string("/usr/bin/python3 -c \"import json; r=json.load(open('") +
                            (dir / "report.json").string() +
                            "')); m=r['methods']; l=[x['label'] for x in m];"
                            " assert l==['nearest_neighbour','nearest_neighbour | cells 30%',"
                            "'nearest_neighbour | no left_shin+right_shin'], l;"
                            " e=[x['summary']['e_dist_mm'] for x in m]; assert e[1]>e[0] and e[2]>e[0], e\"";
  CHECK(std::system(check.c_str()) == 0);
  fs::remove_all(dir);
  fs::remove(log);
}

TEST_CASE("manitrack-evaluate refuses a bad --dropouts item before training, naming it") {
  const fs::path dir = fs::temp_directory_path() / ("manitrack-evaluate-" + std::to_string(::getpid()) + "-" + std::to_string(__LINE__));
  const fs::path log = dir.string() + ".log";
  CHECK(run("--split bandai-10/take-6 --methods nearest_neighbour --dropouts sensor:head --out " + dir.string(), log) != 0);
  const std::string text = slurp(log);
  CHECK(text.find("dropout item 'sensor:head'") != std::string::npos);
  CHECK(text.find("left_shin") != std::string::npos);  // the sensors it knows
  CHECK(text.find("training") == std::string::npos);
  CHECK(!fs::exists(dir));
  fs::remove(log);
}
