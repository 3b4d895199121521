// manitrack-train and manitrack-track end to end, run as the user runs them (subprocesses).
// The data-free cases use a synthetic model (tests/model/synthetic_set.hpp) written by the
// test; the training case uses four real Bandai files when ../shared/data is present.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "../model/synthetic_set.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/data/sensor_csv.hpp"
#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/engine/session.hpp"

using namespace manitrack;
using namespace manitrack::engine;
namespace fs = std::filesystem;

namespace {

const std::string kBin = std::string(MANITRACK_BINARY_DIR) + "/bin/";

struct Result {
  int status = 0;
  std::string out, err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs `command` through the shell with stdout/stderr captured in files of `dir`.
Result run(const std::string& command, const fs::path& dir) {
  const fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  const std::string full = command + " > '" + out.string() + "' 2> '" + err.string() + "'";
  const int raw = std::system(full.c_str());
  Result r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

void write(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
}

struct Workspace {
  fs::path dir;
  Workspace() {
    dir = fs::temp_directory_path() / ("manitrack-apps-test-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~Workspace() { fs::remove_all(dir); }
};

// The synthetic two-activity model with sensors "a" and "b" (pitch/roll), as a file.
fs::path synthetic_model(const fs::path& dir) {
  register_compound_methods();
  PluginRegistry::Options o;
  o.use_environment = false;
  o.use_install_prefix = false;
  static const PluginRegistry registry(o);
  Config config = Config::from_string(synthetic_set::config_text(), "synthetic.ini");
  TrainContext ctx{config, registry, nullptr, false};
  const TrainingSet set = synthetic_set::training_set();
  SensorSetup sensors;
  sensors.sensors = {{"a", "SegA", "EndA"}, {"b", "SegB", "EndB"}};
  sensors.columns = set.sensor_columns;
  TrainedMethod t = train_method("compound", set, sensors, ctx, synthetic_set::config_text());
  const fs::path path = dir / "synthetic.mtm";
  write_model_file(path.string(), t.file);
  return path;
}

std::string sensor_csv(const Eigen::MatrixXd& s) {
  std::string text = "frame,a.pitch,a.roll,b.pitch,b.roll\n";
  char buf[64];
  for (Eigen::Index t = 0; t < s.rows(); ++t) {
    text += std::to_string(t);
    for (Eigen::Index j = 0; j < s.cols(); ++j) {
      std::snprintf(buf, sizeof buf, ",%.6f", s(t, j));
      text += buf;
    }
    text += "\n";
  }
  return text;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

}  // namespace

TEST_CASE("manitrack-track writes one estimate per frame, in a file or streamed", "[apps]") {
  Workspace ws;
  const fs::path model = synthetic_model(ws.dir);
  std::vector<int> truth;
  write(ws.dir / "sensors.csv", sensor_csv(synthetic_set::test_stream(60, &truth)));
  const std::string track = kBin + "manitrack-track --model '" + model.string() + "' ";

  Result r = run(track + "--sensors '" + (ws.dir / "sensors.csv").string() + "' --out '" +
                     (ws.dir / "est.csv").string() + "'",
                 ws.dir);
  INFO(r.err);
  REQUIRE(r.status == 0);
  CHECK(r.out.empty());  // the estimates went to the file
  const auto rows = lines(slurp(ws.dir / "est.csv"));
  REQUIRE(rows.size() == 121);
  CHECK(rows[0] == "frame,activity,activity_id,confidence,reinitialised,x.0,x.1,y.0,y.1,y.2,y.3,y.4,y.5");
  int correct = 0;
  for (int t = 20; t < 120; ++t) {
    if (t >= 60 && t < 80) continue;  // the standing lead-in and the rise of the second activity
    const std::string expected = std::to_string(t) + "," + (truth[t] == 0 ? "left," : "right,");
    correct += rows[t + 1].compare(0, expected.size(), expected) == 0;
  }
  CHECK(correct >= 72);  // of 80

  // --stream through stdin gives the same lines (same seed) and reports latency.
  Result s = run("cat '" + (ws.dir / "sensors.csv").string() + "' | " + track + "--sensors - --stream", ws.dir);
  INFO(s.err);
  REQUIRE(s.status == 0);
  CHECK(s.out == slurp(ws.dir / "est.csv"));
  CHECK_THAT(s.err, Catch::Contains("latency per frame over 120 frames: median"));
  // In a pipe the tracker prints no progress, only the one-line summary.
  CHECK(r.err.find("\r") == std::string::npos);

  // --offline: the whole recording at once, one estimate per frame, deterministic for a seed;
  // a stream cannot be smoothed over its future.
  Result o = run(track + "--offline --sensors '" + (ws.dir / "sensors.csv").string() + "'", ws.dir);
  INFO(o.err);
  REQUIRE(o.status == 0);
  CHECK(lines(o.out).size() == 121);
  CHECK(run(track + "--offline --sensors '" + (ws.dir / "sensors.csv").string() + "'", ws.dir).out == o.out);
  Result so = run("cat '" + (ws.dir / "sensors.csv").string() + "' | " + track + "--sensors - --stream --offline", ws.dir);
  CHECK(so.status != 0);
  CHECK_THAT(so.err, Catch::Contains("--stream needs an online tracker"));

  // Missing values ("nan", empty cells) are accepted.
  write(ws.dir / "gaps.csv", sensor_csv(synthetic_set::test_stream(10)));
  std::string gaps = slurp(ws.dir / "gaps.csv");
  const auto second = gaps.find("\n1,");
  const auto c1 = gaps.find(',', second + 3);
  gaps = gaps.substr(0, second + 3) + "nan" + gaps.substr(c1);  // frame 1: a.pitch = nan
  const auto third = gaps.find("\n2,");
  const auto c2 = gaps.find(',', third + 3);
  gaps = gaps.substr(0, third + 3) + gaps.substr(c2);  // frame 2: a.pitch empty
  write(ws.dir / "gaps.csv", gaps);
  Result g = run(track + "--sensors '" + (ws.dir / "gaps.csv").string() + "'", ws.dir);
  INFO(g.err);
  CHECK(g.status == 0);
  CHECK(lines(g.out).size() == 21);  // header + 20 frames
}

TEST_CASE("manitrack-track refuses bad input with a clear error and no output file", "[apps]") {
  Workspace ws;
  const fs::path model = synthetic_model(ws.dir);
  const std::string good = sensor_csv(synthetic_set::test_stream(5));
  const fs::path out = ws.dir / "est.csv";
  auto attempt = [&](const std::string& csv, bool stream) {
    write(ws.dir / "in.csv", csv);
    fs::remove(out);
    Result r = run(kBin + "manitrack-track --model '" + model.string() + "' --sensors '" + (ws.dir / "in.csv").string() +
                       "' --out '" + out.string() + "'" + (stream ? " --stream" : ""),
                   ws.dir);
    CHECK(r.status == 1);
    CHECK_FALSE(fs::exists(out));
    for (const auto& e : fs::directory_iterator(ws.dir)) {
      CHECK(e.path().filename().string().find("est.csv.tmp") == std::string::npos);
    }
    return r.err;
  };
  for (bool stream : {false, true}) {
    INFO("stream " << stream);
    std::string csv = good;
    csv.insert(csv.find("\n3,") + 1, "2,0.1,0.2\n");  // a row with too few cells
    CHECK_THAT(attempt(csv, stream), Catch::Contains("in.csv:5:") && Catch::Contains("expected"));
    csv = good;
    csv.replace(csv.find("\n2,") + 3, 1, "x");  // not a number
    CHECK_THAT(attempt(csv, stream), Catch::Contains("in.csv:4:") && Catch::Contains("number"));
    csv = good;
    csv.replace(csv.find("b.pitch"), 7, "c.pitch");  // unknown sensor name
    CHECK_THAT(attempt(csv, stream), Catch::Contains("unknown sensor 'c'") &&
                                         Catch::Contains("was trained for sensors a,b (pitch-roll)"));
    CHECK_THAT(attempt("", stream), Catch::Contains("empty"));
    CHECK_THAT(attempt("frame,a.pitch,a.roll,b.pitch,b.roll\n", stream), Catch::Contains("no frames"));
    // A stream from another sensor set (e.g. the six Bandai sensors).
    CHECK_THAT(attempt("frame,left_forearm.pitch,left_forearm.roll\n0,1,2\n", stream),
               Catch::Contains("was trained for sensors a,b"));
  }
  // A file that is not a model.
  write(ws.dir / "not-a-model.mtm", "hello");
  Result r = run(kBin + "manitrack-track --model '" + (ws.dir / "not-a-model.mtm").string() + "' --sensors '" +
                     (ws.dir / "in.csv").string() + "'",
                 ws.dir);
  CHECK(r.status == 1);
  CHECK_THAT(r.err, Catch::Contains("not-a-model.mtm"));
}

TEST_CASE("manitrack-train trains on real BVH files from a manifest and manitrack-track tracks", "[apps][data]") {
  std::string root;
  try {
    root = data::data_root();
  } catch (const Error&) {
    WARN("no motion data (../shared/data or MANITRACK_DATA): skipping the real-data end-to-end case");
    return;
  }
  const fs::path bandai = fs::path(root) / "bandai-namco/dataset-2/data";
  if (!fs::exists(bandai / "dataset-2_wave-right-hand_normal_001.bvh")) {
    WARN("bandai dataset-2 not found under " + root + ": skipping");
    return;
  }
  Workspace ws;
  std::string manifest = "file,subject,activity,take\n";
  for (const char* act : {"wave-right-hand", "raise-up-right-hand"}) {
    for (const char* take : {"001", "002"}) {
      manifest += (bandai / ("dataset-2_" + std::string(act) + "_normal_" + take + ".bvh")).string() + ",normal," + act +
                  "," + take + "\n";
    }
  }
  write(ws.dir / "manifest.csv", manifest);
  const fs::path model = ws.dir / "real.mtm";
  Result t = run(kBin + "manitrack-train --config '" + std::string(MANITRACK_SOURCE_DIR) +
                     "/share/configs/default.ini' --manifest '" + (ws.dir / "manifest.csv").string() +
                     "' --set data.frame_step=2 --set tracker.particles=100 "
                     "--set embedder.k=10 --set embedder.subsample=1 --set embedder.temporal_exclusion=3 --out '" + model.string() + "'",
                 ws.dir);
  INFO(t.err);
  REQUIRE(t.status == 0);
  CHECK_THAT(t.err, Catch::Contains("wrote") && Catch::Contains("2 activities"));
  // A plugin that fails while fitting (default.ini's k = 300 on these few frames) is named with
  // the activity and role it was fitting.
  Result big = run(kBin + "manitrack-train --config '" + std::string(MANITRACK_SOURCE_DIR) +
                       "/share/configs/default.ini' --manifest '" + (ws.dir / "manifest.csv").string() +
                       "' --set data.frame_step=4 --quiet --out '" + (ws.dir / "big.mtm").string() + "'",
                   ws.dir);
  CHECK(big.status == 1);
  CHECK_THAT(big.err, Catch::Contains("activity '") && Catch::Contains("', role embedder, plugin 'laplacian_eigenmaps': ") &&
                          Catch::Contains("k = 300 needs at least 301"));
  CHECK_FALSE(fs::exists(ws.dir / "big.mtm"));
  // Sensors of a held-out take (003), written in the sensor CSV format.
  const ModelFile file = read_model_file(model.string());
  REQUIRE(file.body);
  data::FoldOptions opts;
  opts.frame_step = 2;
  data::MotionFile motion = data::load_motion_file((bandai / "dataset-2_wave-right-hand_normal_003.bvh").string());
  const auto recs = data::make_recordings({motion}, opts, file.body);
  data::SensorStream stream;
  stream.index_column = "frame";
  stream.index = Eigen::VectorXd::LinSpaced(recs[0].sensors.rows(), 0, recs[0].sensors.rows() - 1);
  stream.observations = recs[0].sensors;
  stream.sensors = file.sensors.sensor_names();
  data::write_sensor_csv((ws.dir / "take3.csv").string(), stream);
  Result k = run(kBin + "manitrack-track --model '" + model.string() + "' --sensors '" +
                     (ws.dir / "take3.csv").string() + "'",
                 ws.dir);
  INFO(k.err);
  REQUIRE(k.status == 0);
  const auto rows = lines(k.out);
  REQUIRE(static_cast<Eigen::Index>(rows.size()) == recs[0].sensors.rows() + 1);
  CHECK_THAT(rows[0], Catch::Contains("y.Hips.tilt_x") && Catch::Contains(".qw") && Catch::Contains("Head.x"));
  int wave = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) wave += rows[i].find(",wave-right-hand,") != std::string::npos;
  CHECK(wave > 0.6 * (rows.size() - 1));
}

TEST_CASE("train and evaluate report every config problem at once, before reading any data", "[apps]") {
  Workspace ws;
  const std::string config = std::string(MANITRACK_SOURCE_DIR) + "/share/configs/default.ini";
  // A fold that does not exist: reaching the data would fail differently.
  Result t = run(kBin + "manitrack-train --config '" + config + "' --split no-such/fold --set embedder.k=0 " +
                     "--set tracker.partciles=3 --set pose_regressor.bandwidth_scale=-1 --out '" +
                     (ws.dir / "m.mtm").string() + "'",
                 ws.dir);
  CHECK(t.status == 1);
  // Unknown keys and values outside a plugin's declared range, all in one message, each at its --set.
  CHECK_THAT(t.err, Catch::Contains("--set tracker.partciles=3: unknown key 'partciles' in [tracker]; did you mean 'particles'?"));
  CHECK_THAT(t.err, Catch::Contains("--set embedder.k=0: bad value for 'k' in [embedder]: expected a value in [1, 100000], found 0"));
  CHECK_THAT(t.err, Catch::Contains("--set pose_regressor.bandwidth_scale=-1: bad value for 'bandwidth_scale' in "
                                    "[pose_regressor]: expected a value in (0, ), found -1"));
  CHECK_THAT(t.err, !Catch::Contains("loading"));
  CHECK_FALSE(fs::exists(ws.dir / "m.mtm"));
  // Once every key is known and in range, each plugin checks what a range cannot say (by a trial
  // construction), naming the line (here the --set) that set the value.
  Result r = run(kBin + "manitrack-train --config '" + config + "' --split no-such/fold " +
                     "--set pose_regressor.loo_max_points=2 --out '" + (ws.dir / "m.mtm").string() + "'",
                 ws.dir);
  CHECK(r.status == 1);
  CHECK_THAT(r.err, Catch::Contains("--set pose_regressor.loo_max_points=2: plugin 'nadaraya_watson' ([pose_regressor] in ") &&
                        Catch::Contains("failed to construct: ") && Catch::Contains("loo_max_points must be 0 (all rows) or >= 3, found 2"));
  CHECK_THAT(r.err, !Catch::Contains("loading"));

  // evaluate: every --methods item is checked before the first fold is loaded; a config named
  // without a folder is looked up in the working directory (its folder is ".").
  fs::copy_file(config, ws.dir / "my.ini");
  Result e = run("cd '" + ws.dir.string() + "' && " + kBin + "manitrack-evaluate --config my.ini --split no-such/fold " +
                     "--methods 'my,my[embedder.plugin=pca;embedder.k=5],my[tracker.partciles=1]' --out out",
                 ws.dir);
  CHECK(e.status == 1);
  CHECK_THAT(e.err, Catch::Contains("--methods item 'my[embedder.plugin=pca;embedder.k=5]': --set embedder.k=5: unknown key 'k' "
                             "in [embedder]"));
  CHECK_THAT(e.err, Catch::Contains("--methods item 'my[tracker.partciles=1]': --set tracker.partciles=1: unknown key"));
  CHECK_THAT(e.err, !Catch::Contains("--methods item 'my':"));  // the plain column is fine
  CHECK_THAT(e.err, !Catch::Contains("loading") && !Catch::Contains("neither a config"));
  CHECK_FALSE(fs::exists(ws.dir / "out"));
}
