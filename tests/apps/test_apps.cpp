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
  CHECK(rows[0] == "frame,activity,activity_id,confidence,reinitialised,sensors_observed,x.0,x.1,y.0,y.1,y.2,y.3,y.4,y.5");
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
    // An error in the file is about the file: it does not blame the sensor set (issue 13, #10).
    const std::string not_a_number = attempt(csv, stream);
    CHECK_THAT(not_a_number, Catch::Contains("in.csv:4:") && Catch::Contains("number"));
    CHECK_THAT(not_a_number, !Catch::Contains("trained for"));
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
                     "--set tracker.partciles=3 --set pose_regressor.bandwidth_scale=-1 --set train.frame_step=0 --out '" +
                     (ws.dir / "m.mtm").string() + "'",
                 ws.dir);
  CHECK(t.status == 1);
  // Unknown keys and values outside a plugin's declared range, all in one message, each at its --set.
  CHECK_THAT(t.err, Catch::Contains("--set tracker.partciles=3: unknown key 'partciles' in [tracker]; did you mean 'particles'?"));
  CHECK_THAT(t.err, Catch::Contains("--set embedder.k=0: bad value for 'k' in [embedder]: expected a value in [1, 100000], found 0"));
  CHECK_THAT(t.err, Catch::Contains("--set pose_regressor.bandwidth_scale=-1: bad value for 'bandwidth_scale' in "
                                    "[pose_regressor]: expected a value in (0, ), found -1"));
  // The engine sections' ranges are declared as the plugins' are (engine/schema).
  CHECK_THAT(t.err, Catch::Contains("--set train.frame_step=0: bad value for 'frame_step' in [train]: expected a value "
                                    "in [1, ), found 0"));
  CHECK_THAT(t.err, !Catch::Contains("loading"));
  CHECK_FALSE(fs::exists(ws.dir / "m.mtm"));
  // Keys of an engine section that must go together are checked up front too, at the key named.
  Result h = run(kBin + "manitrack-train --config '" + config + "' --split no-such/fold " +
                     "--set train.readout_bandwidth=own --set train.readout_history=0,-4 --out '" +
                     (ws.dir / "m.mtm").string() + "'",
                 ws.dir);
  CHECK(h.status == 1);
  CHECK_THAT(h.err, Catch::Contains("--set train.readout_history=0,-4: [train] readout_history = 0,-4: needs "
                                    "readout_bandwidth = pooled"));
  CHECK_THAT(h.err, !Catch::Contains("loading"));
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

TEST_CASE("track --set reports every problem at once, each at its --set item, before any sensor data", "[apps]") {
  Workspace ws;
  const fs::path model = synthetic_model(ws.dir);
  // A sensor file that does not exist: reaching the data would fail differently.
  Result t = run(kBin + "manitrack-track --model '" + model.string() + "' --sensors '" + (ws.dir / "none.csv").string() +
                     "' --set tracker.partciles=3 --set tracker.particles=many --set embedder.k=4 --set tracker.mode=",
                 ws.dir);
  CHECK(t.status == 1);
  CHECK_THAT(t.err, Catch::Contains("--set tracker.partciles=3: unknown key 'partciles' in [tracker]; did you mean 'particles'?"));
  CHECK_THAT(t.err, Catch::Contains("--set tracker.particles=many: bad value for 'particles' in [tracker]"));
  CHECK_THAT(t.err, Catch::Contains("--set embedder.k=4: expected tracker.<key>=<value> (only the [tracker] can change "
                                    "after training)"));
  CHECK_THAT(t.err, !Catch::Contains("none.csv"));
  // The same with valid values runs: an empty value is the declared default.
  write(ws.dir / "in.csv", sensor_csv(synthetic_set::test_stream(10)));
  Result ok = run(kBin + "manitrack-track --model '" + model.string() + "' --sensors '" + (ws.dir / "in.csv").string() +
                      "' --set tracker.particles=60 --set tracker.mode= -q",
                  ws.dir);
  CHECK(ok.status == 0);
  CHECK(lines(ok.out).size() == lines(slurp(ws.dir / "in.csv")).size());  // a header and one line per frame
}

// ---- issue 13: hardened inputs, honest outputs (each failed before its fix)

namespace {

std::vector<std::string> cells(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream in(line);
  for (std::string c; std::getline(in, c, ',');) out.push_back(c);
  return out;
}

}  // namespace

TEST_CASE("manitrack-track: write errors on stdout are an error, not exit 0", "[apps][hardening]") {
  if (!fs::exists("/dev/full")) {
    WARN("no /dev/full: skipping");
    return;
  }
  Workspace ws;
  const fs::path model = synthetic_model(ws.dir);
  write(ws.dir / "in.csv", sensor_csv(synthetic_set::test_stream(20)));
  for (const char* mode : {"", " --stream"}) {
    INFO(mode);
    const std::string cmd = kBin + "manitrack-track --model '" + model.string() + "' --sensors '" +
                            (ws.dir / "in.csv").string() + "'" + mode + " > /dev/full 2> '" +
                            (ws.dir / "err.txt").string() + "'";
    const int raw = std::system(cmd.c_str());
    CHECK(WIFEXITED(raw));
    CHECK(WEXITSTATUS(raw) == 1);
    CHECK_THAT(slurp(ws.dir / "err.txt"), Catch::Contains("writing to standard output failed (No space left on device)"));
  }
}

TEST_CASE("manitrack-track: SIGTERM during --stream --out removes the temporary file", "[apps][hardening]") {
  Workspace ws;
  const fs::path model = synthetic_model(ws.dir);
  const std::string rows = sensor_csv(synthetic_set::test_stream(5));
  write(ws.dir / "rows.csv", rows);
  // The tracker reads a FIFO that stays open: it has written its header to est.csv.tmp-<pid>
  // and waits for more frames when the signal comes.
  const std::string d = ws.dir.string();
  write(ws.dir / "term.sh",
        "cd '" + d + "' || exit 9\n"
        "mkfifo fifo\n" +
        kBin + "manitrack-track --model '" + model.string() + "' --sensors fifo --stream --out est.csv 2> err.txt &\n"
        "pid=$!\n"
        "exec 3> fifo\n"
        "cat rows.csv >&3\n"
        "for i in $(seq 200); do ls est.csv.tmp-* > /dev/null 2>&1 && break; sleep 0.05; done\n"
        "ls est.csv.tmp-* > seen.txt 2>&1\n"
        "kill -TERM $pid\n"
        "wait $pid\n"
        "echo $? > status.txt\n"
        "exec 3>&-\n");
  const int raw = std::system(("bash '" + d + "/term.sh'").c_str());
  CHECK(WIFEXITED(raw));
  CHECK_THAT(slurp(ws.dir / "seen.txt"), Catch::Contains("est.csv.tmp-"));  // it was there while running
  CHECK(slurp(ws.dir / "status.txt") == "143\n");  // ended by SIGTERM (128 + 15), as before
  for (const auto& e : fs::directory_iterator(ws.dir)) {
    CHECK(e.path().filename().string().find("est.csv") == std::string::npos);
  }
}

TEST_CASE("manitrack-track refuses directories as model or sensor file, saying so", "[apps][hardening]") {
  Workspace ws;
  const fs::path model = synthetic_model(ws.dir);
  write(ws.dir / "in.csv", sensor_csv(synthetic_set::test_stream(5)));
  Result r = run(kBin + "manitrack-track --model '" + ws.dir.string() + "' --sensors '" + (ws.dir / "in.csv").string() + "'",
                 ws.dir);
  CHECK(r.status == 1);
  CHECK_THAT(r.err, Catch::Contains(ws.dir.string() + ": is a directory, expected a model file (Is a directory)"));
  for (const char* mode : {"", " --stream"}) {
    Result s = run(kBin + "manitrack-track --model '" + model.string() + "' --sensors '" + ws.dir.string() + "'" + mode,
                   ws.dir);
    CHECK(s.status == 1);
    CHECK_THAT(s.err, Catch::Contains("is a directory, expected a sensor CSV"));
  }
}

TEST_CASE("manitrack-track keeps frame numbers exactly and refuses non-integers", "[apps][hardening]") {
  Workspace ws;
  const fs::path model = synthetic_model(ws.dir);
  const std::string head = "frame,a.pitch,a.roll,b.pitch,b.roll\n";
  for (const char* mode : {"", " --stream"}) {
    INFO(mode);
    write(ws.dir / "in.csv", head + "9223372036854775807,1,2,3,4\n-3,1,2,3,4\n");
    Result r = run(kBin + "manitrack-track --model '" + model.string() + "' --sensors '" + (ws.dir / "in.csv").string() +
                       "'" + mode,
                   ws.dir);
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto out = lines(r.out);
    REQUIRE(out.size() == 3);
    CHECK(cells(out[1])[0] == "9223372036854775807");
    CHECK(cells(out[2])[0] == "-3");
    for (const char* bad : {"1.5", "1e30"}) {
      write(ws.dir / "in.csv", head + bad + ",1,2,3,4\n");
      Result b = run(kBin + "manitrack-track --model '" + model.string() + "' --sensors '" +
                         (ws.dir / "in.csv").string() + "'" + mode,
                     ws.dir);
      CHECK(b.status == 1);
      CHECK_THAT(b.err, Catch::Contains("in.csv:2:1: expected a frame number"));
    }
  }
}

TEST_CASE("manitrack-track says how many sensors each frame had, and no data is no confidence", "[apps][hardening]") {
  Workspace ws;
  const fs::path model = synthetic_model(ws.dir);
  // 30 good frames, then 40 frames without any sensor, then 10 with sensor a only.
  std::string text = sensor_csv(synthetic_set::test_stream(15));  // 30 frames
  for (int t = 30; t < 70; ++t) text += std::to_string(t) + ",,,nan,\n";
  const auto last = lines(sensor_csv(synthetic_set::test_stream(5)));
  for (int t = 70; t < 80; ++t) {
    auto c = cells(last[static_cast<std::size_t>(t - 69)]);
    text += std::to_string(t) + "," + c[1] + "," + c[2] + ",,\n";
  }
  write(ws.dir / "gaps.csv", text);
  for (const char* mode : {"", " --stream"}) {
    INFO(mode);
    Result r = run(kBin + "manitrack-track --model '" + model.string() + "' --sensors '" +
                       (ws.dir / "gaps.csv").string() + "'" + mode,
                   ws.dir);
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto out = lines(r.out);
    REQUIRE(out.size() == 81);
    const auto header = cells(out[0]);
    REQUIRE(header[5] == "sensors_observed");
    auto at = [&](int t, int column) { return cells(out[static_cast<std::size_t>(t + 1)])[static_cast<std::size_t>(column)]; };
    CHECK(at(0, 5) == "2");
    CHECK(at(29, 5) == "2");
    CHECK(at(30, 5) == "0");
    CHECK(at(75, 5) == "1");
    // Without data the estimate goes on (the dynamics' prediction) with a confidence halving
    // every 15 frames from the last observed frame's.
    const double c29 = std::stod(at(29, 3));
    CHECK(std::stod(at(44, 3)) == Approx(c29 / 2).epsilon(1e-5));
    CHECK(std::stod(at(59, 3)) == Approx(c29 / 4).epsilon(1e-5));
    CHECK_FALSE(at(50, 1).empty());
    for (int t = 0; t < 80; ++t) CHECK(out[static_cast<std::size_t>(t + 1)].find("nan") == std::string::npos);
  }
  // A sequence without any data is refused (in a stream: flagged by confidence 0 and exit 1).
  std::string none = "frame,a.pitch,a.roll,b.pitch,b.roll\n";
  for (int t = 0; t < 20; ++t) none += std::to_string(t) + ",,,,\n";
  write(ws.dir / "none.csv", none);
  Result n = run(kBin + "manitrack-track --model '" + model.string() + "' --sensors '" + (ws.dir / "none.csv").string() +
                     "' --out '" + (ws.dir / "est.csv").string() + "'",
                 ws.dir);
  CHECK(n.status == 1);
  CHECK_THAT(n.err, Catch::Contains("none.csv: no sensor has a value in any frame"));
  CHECK_FALSE(fs::exists(ws.dir / "est.csv"));
  Result ns = run(kBin + "manitrack-track --model '" + model.string() + "' --sensors '" + (ws.dir / "none.csv").string() +
                      "' --stream",
                  ws.dir);
  CHECK(ns.status == 1);
  CHECK_THAT(ns.err, Catch::Contains("no sensor has a value in any frame"));
  const auto streamed = lines(ns.out);
  REQUIRE(streamed.size() == 21);
  for (std::size_t i = 1; i < streamed.size(); ++i) CHECK(std::stod(cells(streamed[i])[3]) == 0.0);
}

TEST_CASE("manitrack-train and manitrack-plugins refuse a directory as --config", "[apps][hardening]") {
  Workspace ws;
  Result p = run(kBin + "manitrack-plugins --config '" + ws.dir.string() + "'", ws.dir);
  CHECK(p.status != 0);
  CHECK_THAT(p.err, Catch::Contains("is a directory, expected a config file"));
  Result t = run(kBin + "manitrack-train --config '" + ws.dir.string() + "' --split bandai-10/take-6 --out '" +
                     (ws.dir / "m.mtm").string() + "'",
                 ws.dir);
  CHECK(t.status != 0);
  CHECK_THAT(t.err, Catch::Contains("is a directory, expected a config file"));
}
