#include <catch2/catch.hpp>

#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <iterator>
#include <filesystem>

#include "helpers.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/data/ground_truth.hpp"
#include "manitrack/data/sensor_csv.hpp"

using namespace manitrack::data;
namespace fs = std::filesystem;

namespace {

int run(const std::string& args) {
  const std::string cmd = std::string(MANITRACK_BINARY_DIR) + "/bin/manitrack-synth " + args + " 2>/dev/null";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

}  // namespace

TEST_CASE("manitrack-synth writes readable sensors + truth, refuses to overwrite, leaves nothing on failure",
          "[data][synth][real]") {
  const std::string root = test_data::real_data_root();
  if (root.empty()) {
    WARN("real data not found: skipped");
    return;
  }
  const fs::path base = fs::temp_directory_path() / "manitrack_test_synth";
  fs::remove_all(base);
  fs::create_directories(base);
  const std::string bvh = root + "/bandai-namco/dataset-2/data/dataset-2_wave-right-hand_normal_003.bvh";
  const fs::path out = base / "wave";
  REQUIRE(run("--bvh " + bvh + " --out " + out.string() + " --noise --seed 3 --frame-step 2") == 0);

  std::vector<std::string> names;
  for (const auto& s : skeleton_profile("bandai-2").sensors) names.push_back(s.name);
  const SensorStream st = read_sensor_csv((out / "sensors.csv").string(), names, Observation::PitchRoll);
  const GroundTruth gt = read_ground_truth(out.string());
  CHECK(st.observations.rows() > 50);
  CHECK(gt.positions.rows() == st.observations.rows());
  CHECK(gt.activity.front() == "wave-right-hand");
  CHECK(gt.poses.cols() == 62);
  CHECK(gt.joints.size() == 21);

  // Same seed, same bytes; the output folder is refused unless --force.
  CHECK(run("--bvh " + bvh + " --out " + out.string() + " --noise --seed 3 --frame-step 2") != 0);
  const fs::path out2 = base / "wave2";
  REQUIRE(run("--bvh " + bvh + " --out " + out2.string() + " --noise --seed 3 --frame-step 2") == 0);
  const SensorStream st2 = read_sensor_csv((out2 / "sensors.csv").string(), names, Observation::PitchRoll);
  CHECK((st2.observations.array() == st.observations.array()).all());
  CHECK(run("--bvh " + bvh + " --out " + out.string() + " --force --frame-step 2") == 0);
  const SensorStream clean = read_sensor_csv((out / "sensors.csv").string(), names, Observation::PitchRoll);
  CHECK((clean.observations - st.observations).cwiseAbs().maxCoeff() > 0.5);

  // A failing run (missing input) creates neither the output nor a temporary folder.
  CHECK(run("--bvh " + base.string() + "/missing.bvh --out " + (base / "never").string()) != 0);
  CHECK_FALSE(fs::exists(base / "never"));
  int entries = 0;
  for (const auto& e : fs::directory_iterator(base)) {
    (void)e;
    ++entries;
  }
  CHECK(entries == 2);  // wave, wave2
  fs::remove_all(base);
}

TEST_CASE("manitrack-synth: SIGTERM while writing removes its temporary output folder", "[data][synth][real]") {
  const std::string root = test_data::real_data_root();
  if (root.empty()) {
    WARN("real data not found: skipped");
    return;
  }
  const fs::path base = fs::temp_directory_path() / ("manitrack_test_synth_term_" + std::to_string(::getpid()));
  fs::remove_all(base);
  fs::create_directories(base);
  const std::string bvh = root + "/bandai-namco/dataset-2/data/dataset-2_wave-right-hand_normal_003.bvh";
  // The BVH comes through a FIFO: synth reads it once for the sequence, writes the sequence into
  // its temporary folder, then (--quaternions) opens the FIFO again and blocks there, with the
  // temporary folder and its files on disk, until the signal comes.
  std::ofstream(base / "term.sh") << "cd '" << base.string() << "' || exit 9\n"
      << "mkfifo in.bvh\n"
      << MANITRACK_BINARY_DIR << "/bin/manitrack-synth --bvh in.bvh --quaternions --out out 2> err.txt &\n"
      << "pid=$!\n"
      << "cat '" << bvh << "' > in.bvh\n"
      << "for i in $(seq 400); do ls .out.tmp-*/sensors.csv > /dev/null 2>&1 && break; sleep 0.05; done\n"
      << "ls -a .out.tmp-* > seen.txt 2>&1\n"
      << "kill -TERM $pid\n"
      << "wait $pid\n"
      << "echo $? > status.txt\n";
  const int raw = std::system(("bash '" + (base / "term.sh").string() + "'").c_str());
  CHECK(WIFEXITED(raw));
  auto slurp = [](const fs::path& p) {
    std::ifstream in(p);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  };
  CHECK_THAT(slurp(base / "seen.txt"), Catch::Contains("sensors.csv"));  // it was there while running
  CHECK(slurp(base / "status.txt") == "143\n");                           // ended by SIGTERM (128 + 15)
  for (const auto& e : fs::directory_iterator(base)) {
    INFO(e.path().string());
    CHECK(e.path().filename().string().find("out") == std::string::npos);  // neither out nor .out.tmp-*
  }
  fs::remove_all(base);
}
