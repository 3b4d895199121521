#include <catch2/catch.hpp>

#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <thread>

#include "manitrack/data/history.hpp"
#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/engine/registry.hpp"
#include "manitrack/engine/session.hpp"
#include "manitrack/engine/train.hpp"
#include "manitrack/sdk/error.hpp"
#include "manitrack/sdk/memory.hpp"
#include "manitrack/sdk/version.hpp"
#include "synthetic_set.hpp"

using namespace manitrack;
using namespace manitrack::engine;
namespace fs = std::filesystem;

namespace {

PluginRegistry::Options build_tree_only() {
  PluginRegistry::Options o;
  o.use_environment = false;
  o.use_install_prefix = false;
  return o;
}

const PluginRegistry& registry() {
  static const PluginRegistry r(build_tree_only());
  return r;
}

struct Trained {
  std::unique_ptr<Estimator> estimator;
  ModelFile file;
};

// Trains once per method and set of --set style overrides and caches (training takes a
// fraction of a second, but several cases share it).
const Trained& trained(const std::string& method, const std::vector<std::string>& overrides = {}) {
  static std::map<std::string, Trained> cache;
  std::string key = method;
  for (const auto& o : overrides) key += ";" + o;
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  register_compound_methods();
  Config config = Config::from_string(synthetic_set::config_text(), "synthetic.ini");
  config.set_override("model.method=" + method);
  for (const auto& o : overrides) config.set_override(o);
  TrainContext ctx{config, registry(), nullptr, false};
  const TrainingSet set = synthetic_set::training_set();
  SensorSetup sensors;
  sensors.sensors = {{"a", "SegA", "EndA", "left"}, {"b", "SegB", "EndB", "right"}};
  sensors.columns = set.sensor_columns;
  TrainedMethod t = train_method(method, set, sensors, ctx, synthetic_set::config_text());
  return cache[key] = Trained{std::move(t.estimator), std::move(t.file)};
}

std::vector<FrameEstimate> run(Estimator& e, const Eigen::MatrixXd& s, std::uint64_t seed) {
  std::vector<FrameEstimate> out;
  e.reset(seed);
  FrameEstimate est;
  for (Eigen::Index t = 0; t < s.rows(); ++t) {
    e.step(s.row(t).transpose(), est);
    out.push_back(est);
  }
  return out;
}

std::string model_bytes() { return serialize_model(trained("compound").file); }

}  // namespace

TEST_CASE("the compound model trains on a synthetic set and tracks both activities", "[model]") {
  const Trained& t = trained("compound");
  REQUIRE(t.estimator->method() == "compound");
  const auto& model = dynamic_cast<const CompoundEstimator&>(*t.estimator).model();
  REQUIRE(model.manifolds.size() == 2);
  CHECK(model.standing_pose.norm() < 0.01);  // every clip starts at y = 0
  for (const auto& m : model.manifolds) {
    CHECK(m.frames == 320);
    CHECK(m.latent_dim == 2);
    CHECK(m.components.size() == 5);
    CHECK(m.components[0].plugin == "laplacian_eigenmaps");
    CHECK(m.var_s_residual.maxCoeff() < m.var_s_data.maxCoeff());  // the map explains most of S
  }
  std::vector<int> truth;
  const Eigen::MatrixXd s = synthetic_set::test_stream(120, &truth);
  auto est = run(*t.estimator, s, 3);
  int correct = 0, counted = 0;
  for (std::size_t f = 0; f < est.size(); ++f) {
    if (f % 120 < 15) continue;  // the standing lead-in and the first rise are ambiguous
    ++counted;
    correct += est[f].activity == truth[f];
  }
  INFO(correct << " of " << counted << " frames classified correctly");
  CHECK(correct >= 0.9 * counted);
}

TEST_CASE("a model file round trip gives bit-identical tracking", "[model]") {
  const Trained& t = trained("compound");
  const std::string bytes = model_bytes();
  ModelFile back = parse_model(bytes, "memory.mtm");
  CHECK(back.method == "compound");
  CHECK(back.activities == t.file.activities);
  CHECK(back.sensors.columns == t.file.sensors.columns);
  CHECK(back.sensors.sensor_names() == std::vector<std::string>{"a", "b"});
  REQUIRE(back.sensors.sensors.size() == 2);
  CHECK(back.sensors.sensors[0].side == "left");  // mounting mirror survives the file
  CHECK(back.sensors.sensors[0].toward == "EndA");
  CHECK(back.sensors.sensors[1].side == "right");
  CHECK(back.config_text == synthetic_set::config_text());
  CHECK(back.sdk_abi == MANITRACK_SDK_ABI_VERSION);
  CHECK(serialize_model(back) == bytes);  // stable encoding
  std::unique_ptr<Estimator> reloaded = load_estimator(back, registry());
  const Eigen::MatrixXd s = synthetic_set::test_stream(60);
  auto a = run(*t.estimator, s, 5), b = run(*reloaded, s, 5);
  REQUIRE(a.size() == b.size());
  for (std::size_t f = 0; f < a.size(); ++f) {
    CHECK(a[f].activity == b[f].activity);
    CHECK(a[f].pose == b[f].pose);
    CHECK(a[f].latent == b[f].latent);
  }
}

// The structure of share/configs/default.ini on the synthetic set: gridded regressions, a
// tabulated switching prior, per-activity readouts on every 2nd frame and the pooled readout.
const std::vector<std::string> kDefaultLike = {
    "pose_regressor.evaluation=grid", "sensor_regressor.evaluation=grid", "pose_readout.plugin=nadaraya_watson",
    "pose_readout.bandwidth_rule=scott", "pose_readout.bandwidth_mode=scalar", "train.readout_inputs=sensors",
    "train.readout_bandwidth=pooled", "train.readout_frame_step=2", "tracker.switch_grid=16",
    "tracker.pose_estimate=readout_bayes"};

void require_identical(const std::vector<FrameEstimate>& a, const std::vector<FrameEstimate>& b) {
  REQUIRE(a.size() == b.size());
  int differ = 0;
  for (std::size_t f = 0; f < a.size(); ++f) {
    differ += a[f].activity != b[f].activity || a[f].pose != b[f].pose || a[f].latent != b[f].latent ||
              a[f].confidence != b[f].confidence;
  }
  CHECK(differ == 0);
}

std::size_t matrix_bytes(const StateArchive& ar) {
  std::size_t n = 0;
  for (const auto& [k, v] : ar.entries())
    if (const auto* m = std::get_if<Eigen::MatrixXd>(&v)) n += sizeof(double) * static_cast<std::size_t>(m->size());
  return n;
}

TEST_CASE("a default-like model reloads to bit-identical estimates, storing shared rows once", "[model]") {
  const Trained& t = trained("compound", kDefaultLike);
  const Eigen::MatrixXd s = synthetic_set::test_stream(60);
  const auto reference = run(*t.estimator, s, 7);
  const std::string bytes = serialize_model(t.file);
  // The readouts' rows are the regressors' rows (every 2nd), the pooled readout's the
  // readouts', the latent coordinates appear five times: each is stored once.
  INFO("file " << bytes.size() << " bytes, its matrices " << matrix_bytes(t.file.estimator) << " bytes");
  CHECK(bytes.size() < 0.75 * static_cast<double>(matrix_bytes(t.file.estimator)));
  ModelFile back = parse_model(bytes, "memory.mtm");
  CHECK(serialize_model(back) == bytes);  // stable encoding
  REQUIRE(back.estimator.entries().size() == t.file.estimator.entries().size());
  for (const auto& [key, value] : t.file.estimator.entries()) {
    INFO(key);
    REQUIRE(back.estimator.has(key));
    CHECK(back.estimator.entries().at(key) == value);  // bit for bit (no NaN is stored)
  }
  // The trainer's tracker tabulated its switching prior; the file keeps the tables.
  CHECK(back.estimator.get_int("model/switching_tables") == 2);

  SECTION("restored by moving the state (manitrack-track)") {
    std::unique_ptr<Estimator> reloaded = take_estimator(back, registry());
    CHECK(back.estimator.entries().empty());
    require_identical(reference, run(*reloaded, s, 7));
  }
  SECTION("restored from a kept state") {
    require_identical(reference, run(*load_estimator(back, registry()), s, 7));
  }
  SECTION("without the stored tables: tabulated again from the regressors' grids, built at first use") {
    for (auto it = back.estimator.entries().begin(); it != back.estimator.entries().end();)
      it = it->first.rfind("model/switching_table", 0) == 0 ? back.estimator.entries().erase(it) : std::next(it);
    require_identical(reference, run(*take_estimator(back, registry()), s, 7));
  }
  SECTION("read from a file (mapped) and from a named pipe (read): the same entries and estimates") {
    const fs::path dir = fs::temp_directory_path() / ("manitrack-model-map-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const fs::path file = dir / "m.mtm", pipe = dir / "m.fifo";
    { std::ofstream(file, std::ios::binary) << bytes; }
    REQUIRE(::mkfifo(pipe.c_str(), 0600) == 0);
    std::thread writer([&] { std::ofstream(pipe, std::ios::binary) << bytes; });
    ModelFile from_pipe = read_model_file(pipe.string());  // not a regular file: read, not mapped
    writer.join();
    ModelFile from_file = read_model_file(file.string());
    for (const ModelFile* m : {&from_file, &from_pipe}) {
      REQUIRE(m->estimator.entries().size() == t.file.estimator.entries().size());
      for (const auto& [key, value] : t.file.estimator.entries()) {
        INFO(key);
        REQUIRE(m->estimator.has(key));
        CHECK(m->estimator.entries().at(key) == value);
      }
    }
    require_identical(reference, run(*take_estimator(from_file, registry()), s, 7));
    CHECK_THROWS_WITH(read_model_file(dir.string()), Catch::Contains("is a directory"));
    fs::remove_all(dir);
  }
  SECTION("a file of format version 2 asks for retraining") {
    std::string old = bytes;
    old[8] = 2;
    CHECK_THROWS_WITH(parse_model(old, "old.mtm"),
                      Catch::Contains("old.mtm") && Catch::Contains("format version 2") && Catch::Contains("retrain"));
  }
}

TEST_CASE("the global manifold trains one manifold and reports activities from its neighbours", "[model]") {
  const Trained& t = trained("global_manifold");
  REQUIRE(t.estimator->method() == "global_manifold");
  const auto& model = dynamic_cast<const CompoundEstimator&>(*t.estimator).model();
  REQUIRE(model.manifolds.size() == 1);
  CHECK(model.manifolds[0].frames == 640);
  std::vector<int> truth;
  const Eigen::MatrixXd s = synthetic_set::test_stream(80, &truth);
  auto est = run(*t.estimator, s, 1);
  int seen[2] = {0, 0};
  for (const auto& e : est) {
    REQUIRE((e.activity == 0 || e.activity == 1));
    ++seen[e.activity];
  }
  CHECK(seen[0] > 0);
  CHECK(seen[1] > 0);
  ModelFile back = parse_model(serialize_model(t.file), "g.mtm");
  auto reloaded = load_estimator(back, registry());
  CHECK(reloaded->method() == "global_manifold");
}

TEST_CASE("damaged model files are refused with a clear error", "[model]") {
  const std::string good = model_bytes();
  SECTION("truncated") {
    CHECK_THROWS_WITH(parse_model(good.substr(0, good.size() - 100), "m.mtm"),
                      Catch::Contains("m.mtm") && Catch::Contains("truncated"));
    CHECK_THROWS_WITH(parse_model(good.substr(0, 20), "m.mtm"), Catch::Contains("truncated"));
    CHECK_THROWS_WITH(parse_model("", "m.mtm"), Catch::Contains("truncated"));
  }
  SECTION("corrupt payload") {
    std::string bad = good;
    bad[bad.size() / 2] ^= 0x5a;
    CHECK_THROWS_WITH(parse_model(bad, "m.mtm"), Catch::Contains("corrupt") && Catch::Contains("checksum"));
  }
  SECTION("wrong magic") {
    std::string bad = good;
    bad[0] = 'X';
    CHECK_THROWS_WITH(parse_model(bad, "m.mtm"), Catch::Contains("not a manitrack model file"));
    CHECK_THROWS_WITH(parse_model("hello world, this is a text file and not a model", "notes.txt"),
                      Catch::Contains("notes.txt") && Catch::Contains("not a manitrack model file"));
  }
  SECTION("another format version") {
    std::string bad = good;
    bad[8] = 99;
    CHECK_THROWS_WITH(parse_model(bad, "m.mtm"), Catch::Contains("format version 99") && Catch::Contains("retrain"));
  }
  SECTION("another SDK ABI") {
    std::string bad = good;
    bad[12] = static_cast<char>(MANITRACK_SDK_ABI_VERSION + 1);
    CHECK_THROWS_WITH(parse_model(bad, "m.mtm"), Catch::Contains("SDK ABI") && Catch::Contains("retrain"));
  }
  SECTION("missing plugin") {
    PluginRegistry::Options none;
    none.use_environment = false;
    none.use_build_tree = false;
    none.use_install_prefix = false;
    const PluginRegistry empty(none);
    ModelFile m = parse_model(good, "m.mtm");
    CHECK_THROWS_WITH(load_estimator(m, empty),
                      Catch::Contains("needs plugin 'laplacian_eigenmaps'") && Catch::Contains("activity 'left'"));
  }
  SECTION("unknown method") {
    ModelFile m = parse_model(good, "m.mtm");
    m.method = "compund";
    CHECK_THROWS_WITH(load_estimator(m, registry()), Catch::Contains("did you mean 'compound'"));
  }
  SECTION("a plugin state that does not load") {
    ModelFile m = parse_model(good, "m.mtm");
    m.estimator.entries()["model/manifold.1.pose_regressor:state_version"] = std::int64_t{42};
    CHECK_THROWS_WITH(load_estimator(m, registry()),
                      Catch::Contains("activity 'right'") && Catch::Contains("pose_regressor"));
  }
}

TEST_CASE("model files are written atomically", "[model]") {
  const fs::path dir = fs::temp_directory_path() / ("manitrack-model-test-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path path = dir / "m.mtm";
  write_model_file(path.string(), trained("compound").file);
  const auto size = fs::file_size(path);
  ModelFile back = read_model_file(path.string());
  CHECK(back.method == "compound");
  // Make the temporary file impossible to create (a directory sits at its name): the write
  // fails and the good model stays as it was.
  fs::create_directories(path.string() + ".tmp-" + std::to_string(::getpid()));
  CHECK_THROWS_WITH(write_model_file(path.string(), trained("global_manifold").file), Catch::Contains("m.mtm"));
  CHECK(fs::file_size(path) == size);
  CHECK(read_model_file(path.string()).method == "compound");
  CHECK_THROWS_WITH(read_model_file((dir / "absent.mtm").string()), Catch::Contains("cannot open model file"));
  CHECK_THROWS_WITH(write_model_file((dir / "no" / "such" / "dir.mtm").string(), back), Catch::Contains("cannot write"));
  fs::remove_all(dir);
}

TEST_CASE("y0 comes from the clips that start standing", "[model]") {
  TrainingSet set = synthetic_set::training_set();
  // A clip that starts mid-cycle, moving fast from its first frame (like bandai's walks).
  data::Recording walk = synthetic_set::recording(0, 9, 100, 0, 5);
  walk.name = "walk_mid_stride";
  for (Eigen::Index t = 0; t < walk.poses.rows(); ++t) {
    walk.poses.row(t) = synthetic_set::pose(0, 2.0 + 2 * M_PI * t / 10.0, 1.0);
  }
  set.recordings.push_back(walk);
  StandingPoseResult r = standing_pose(set.recordings);
  CHECK(r.pose.norm() < 0.01);
  REQUIRE(r.rejected.size() == 1);
  CHECK(r.rejected[0] == "walk_mid_stride");
  CHECK(r.used.size() == 4);
  StandingPoseOptions only;
  only.activities = {"right"};
  CHECK(standing_pose(set.recordings, only).used.size() == 2);
  only.activities = {"jump"};
  CHECK_THROWS_WITH(standing_pose(set.recordings, only), Catch::Contains("no recording"));
}

TEST_CASE("training-set problems are reported before training", "[model]") {
  TrainingSet set = synthetic_set::training_set();
  set.recordings[1].sensors.conservativeResize(Eigen::NoChange, 3);
  CHECK_THROWS_WITH(set.validate(), Catch::Contains("left_1") && Catch::Contains("sensor columns"));
  set = synthetic_set::training_set();
  set.activity_of[0] = 5;
  CHECK_THROWS_WITH(set.validate(), Catch::Contains("activity index 5"));
  set = synthetic_set::training_set();
  set.activities.push_back("jump");
  CHECK_THROWS_WITH(set.validate(), Catch::Contains("'jump' has no training frames"));
}

TEST_CASE("the tabulated switching prior tracks like the exact one", "[model]") {
  // switch_grid replaces f_{x→y} of every particle by a bilinear table of the switching
  // distance; on the synthetic set the two must agree on nearly every frame.
  const Trained& t = trained("compound");
  auto& compound = dynamic_cast<CompoundEstimator&>(*t.estimator);
  const TrackerOptions stored = compound.options();
  std::vector<int> truth;
  const Eigen::MatrixXd s = synthetic_set::test_stream(120, &truth);
  TrackerOptions exact = stored, table = stored;
  exact.switch_grid = 0;
  table.switch_grid = 64;
  compound.set_options(exact);
  auto a = run(compound, s, 3);
  compound.set_options(table);
  auto b = run(compound, s, 3);
  compound.set_options(stored);
  int agree = 0, correct_a = 0, correct_b = 0;
  for (std::size_t f = 0; f < a.size(); ++f) {
    agree += a[f].activity == b[f].activity;
    if (f % 120 >= 15) {
      correct_a += a[f].activity == truth[f];
      correct_b += b[f].activity == truth[f];
    }
  }
  INFO("agree " << agree << "/240, correct exact " << correct_a << ", tabulated " << correct_b);
  CHECK(agree >= 0.95 * 240);
  CHECK(correct_b >= correct_a - 5);
}

namespace {
// Mean Euclidean pose error over the frames after each activity's ambiguous lead-in.
double pose_error(const std::vector<FrameEstimate>& est, const Eigen::MatrixXd& truth, int frames) {
  double sum = 0;
  int n = 0;
  for (std::size_t f = 0; f < est.size(); ++f) {
    if (static_cast<int>(f) % frames < 15) continue;
    sum += (est[f].pose - truth.row(static_cast<Eigen::Index>(f)).transpose()).norm();
    ++n;
  }
  return sum / n;
}
}  // namespace

TEST_CASE("the optional pose readout is trained, stored, and read out with the observation", "[model]") {
  const std::vector<std::string> with_readout{"pose_readout.plugin=nadaraya_watson"};
  const Trained& t = trained("compound", with_readout);
  auto& compound = dynamic_cast<CompoundEstimator&>(*t.estimator);
  const CompoundModel& model = compound.model();
  REQUIRE(model.has_pose_readout());
  for (const auto& m : model.manifolds) {
    REQUIRE(m.components.size() == 6);
    CHECK(m.components[5].role == "pose_readout");
    CHECK(m.components[5].plugin == "nadaraya_watson");
    CHECK(m.pose_readout->input_dim() == m.latent_dim + 4);  // [x s]
  }
  CHECK_FALSE(dynamic_cast<const CompoundEstimator&>(*trained("compound").estimator).model().has_pose_readout());

  const int frames = 120;
  const Eigen::MatrixXd s = synthetic_set::test_stream(frames);
  const Eigen::MatrixXd truth = synthetic_set::test_poses(frames);
  const TrackerOptions stored = compound.options();
  TrackerOptions latent = stored, readout = stored, mixture = stored;
  latent.pose_estimate = TrackerOptions::PoseEstimate::Latent;
  readout.pose_estimate = TrackerOptions::PoseEstimate::Readout;
  mixture.pose_estimate = TrackerOptions::PoseEstimate::ReadoutMixture;
  compound.set_options(latent);
  const auto a = run(compound, s, 3);
  compound.set_options(readout);
  const auto b = run(compound, s, 3);
  compound.set_options(mixture);
  const auto c = run(compound, s, 3);
  // The readout changes the pose only, never the filter: same activities and latents.
  for (std::size_t f = 0; f < a.size(); ++f) {
    REQUIRE(a[f].activity == b[f].activity);
    REQUIRE(a[f].latent == b[f].latent);
    REQUIRE(a[f].latent == c[f].latent);
  }
  const double e_latent = pose_error(a, truth, frames), e_readout = pose_error(b, truth, frames),
               e_mixture = pose_error(c, truth, frames);
  INFO("mean pose error: latent " << e_latent << ", readout " << e_readout << ", mixture " << e_mixture);
  CHECK(e_readout < e_latent);
  CHECK(e_mixture < e_latent);

  // Frame 40 with its second sensor value missing, after 40 complete frames: the pose and
  // f_x->y of the reported latent (what missing_values = fallback reports).
  const auto missing_frame = [&](const TrackerOptions& options) {
    compound.set_options(options);
    compound.reset(3);
    FrameEstimate est;
    for (Eigen::Index f = 0; f < 40; ++f) compound.step(s.row(f).transpose(), est);
    Eigen::VectorXd partial = s.row(40).transpose();
    partial[1] = std::numeric_limits<double>::quiet_NaN();
    compound.step(partial, est);
    const Eigen::MatrixXd latent_pose = model.manifolds[est.activity].pose_regressor->predict(est.latent.transpose());
    return std::make_pair(est.pose, latent_pose);
  };
  SECTION("missing_values = fallback: a frame with a missing sensor value reports f_x->y of the latent estimate") {
    TrackerOptions fallback = readout;
    fallback.missing_values = TrackerOptions::MissingValues::Fallback;
    const auto [pose, expected] = missing_frame(fallback);
    CHECK((pose.transpose() - expected).norm() < 1e-12);
  }
  SECTION("missing_values = impute (the default): the readout still reads the frame, with the value imputed") {
    const auto [pose, latent_pose] = missing_frame(readout);
    CHECK(pose.allFinite());
    CHECK((pose.transpose() - latent_pose).norm() > 1e-6);  // not the fallback
  }
  SECTION("the readout survives the model file") {
    compound.set_options(readout);
    const auto before = run(compound, s, 5);
    ModelFile back = parse_model(serialize_model(t.file), "r.mtm");
    std::unique_ptr<Estimator> reloaded = load_estimator(back, registry());
    auto& again = dynamic_cast<CompoundEstimator&>(*reloaded);
    REQUIRE(again.model().has_pose_readout());
    again.set_options(readout);
    const auto after = run(again, s, 5);
    for (std::size_t f = 0; f < before.size(); ++f) REQUIRE(before[f].pose == after[f].pose);
  }
  SECTION("sensors-only inputs") {
    const Trained& so = trained("compound", {"pose_readout.plugin=nadaraya_watson", "train.readout_inputs=sensors"});
    auto& e = dynamic_cast<CompoundEstimator&>(*so.estimator);
    CHECK(e.model().manifolds[0].pose_readout->input_dim() == 4);
    e.set_options(readout);
    CHECK(pose_error(run(e, s, 3), truth, frames) < e_latent);
  }
  compound.set_options(stored);
}

TEST_CASE("pose_estimate = readout needs a model with a pose readout", "[model]") {
  auto& compound = dynamic_cast<CompoundEstimator&>(*trained("compound").estimator);
  TrackerOptions o = compound.options();
  o.pose_estimate = TrackerOptions::PoseEstimate::Readout;
  CHECK_THROWS_WITH(compound.set_options(o),
                    Catch::Contains("[tracker] pose_estimate = readout, but the model has no pose_readout"));
  // A choice is an enum once parsed: an unknown value fails in from(), naming every choice.
  std::map<std::string, std::string> values = TrackerOptions::table().print(o);
  values["pose_estimate"] = "posterior";
  CHECK_THROWS_WITH(TrackerOptions::from(ParameterValues(values, "[tracker]")),
                    Catch::Contains("pose_estimate must be latent, readout, readout_mixture or readout_bayes, found 'posterior'"));
}

namespace {
// Overrides for a model with sensors-only readouts sharing one pooled bandwidth, exact kernel
// sums (so the decompositions below hold to rounding), plus `more`.
std::vector<std::string> pooled_readout(const std::vector<std::string>& more = {}) {
  std::vector<std::string> o{"pose_readout.plugin=nadaraya_watson", "pose_readout.bandwidth_mode=scalar",
                             "pose_readout.evaluation=exact", "train.readout_inputs=sensors",
                             "train.readout_bandwidth=pooled"};
  o.insert(o.end(), more.begin(), more.end());
  return o;
}
}  // namespace

TEST_CASE("readout_bayes with a uniform activity weight is exactly the pooled sensor -> pose regression", "[model]") {
  // Exact kernel sums on both sides, so the decomposition sum_a q_a(s) readout_a(s) can be checked
  // to rounding.
  const Trained& t = trained("compound", pooled_readout());
  auto& compound = dynamic_cast<CompoundEstimator&>(*t.estimator);
  const CompoundModel& model = compound.model();
  REQUIRE(model.pooled_readout);
  CHECK(model.pooled_readout->group_count() == 2);  // grouped by activity
  CHECK(model.pooled_readout->output_dim() == 6);
  const std::string h = model.pooled_readout_record.parameters.at("bandwidth");
  for (const auto& m : model.manifolds) {
    CHECK(m.components[5].parameters.at("bandwidth_rule") == "fixed");
    CHECK(m.components[5].parameters.at("bandwidth") == h);  // one bandwidth for every readout
  }
  // The reference: one regression over every training frame with that bandwidth.
  const TrainingSet set = synthetic_set::training_set();
  Eigen::Index rows = 0;
  for (const auto& r : set.recordings) rows += r.sensors.rows();
  Eigen::MatrixXd S(rows, 4), Y(rows, 6);
  rows = 0;
  for (const auto& r : set.recordings) {
    S.middleRows(rows, r.sensors.rows()) = r.sensors;
    Y.middleRows(rows, r.poses.rows()) = r.poses;
    rows += r.sensors.rows();
  }
  auto pooled = registry().create<Regressor>(
      "nadaraya_watson", {{"bandwidth_rule", "fixed"}, {"bandwidth", h}, {"evaluation", "exact"}}, "test");
  pooled->fit(S, Y);

  const Eigen::MatrixXd s = synthetic_set::test_stream(60);
  TrackerOptions o = compound.options();
  o.pose_estimate = TrackerOptions::PoseEstimate::ReadoutBayes;
  o.readout_prior_blend = 1;
  o.readout_min_mass = 0;
  compound.set_options(o);
  const auto est = run(compound, s, 2);
  const Eigen::MatrixXd expected = pooled->predict(s);
  double worst = 0;
  for (std::size_t f = 0; f < est.size(); ++f) {
    worst = std::max(worst, (est[f].pose.transpose() - expected.row(static_cast<Eigen::Index>(f))).cwiseAbs().maxCoeff());
  }
  INFO("largest difference to the pooled regression: " << worst);
  CHECK(worst < 1e-9);

  // Trusting the filter's posterior (blend 0) changes the pose but keeps it close to the truth.
  o.readout_prior_blend = 0;
  compound.set_options(o);
  const auto trusting = run(compound, s, 2);
  double moved = 0;
  for (std::size_t f = 0; f < est.size(); ++f) moved = std::max(moved, (trusting[f].pose - est[f].pose).norm());
  CHECK(moved > 1e-6);

  SECTION("readout_frame_step thins the readouts and the pooled readout, not the bandwidth tuning") {
    const Trained& thin = trained("compound", pooled_readout({"train.readout_frame_step=4"}));
    const CompoundModel& m4 = dynamic_cast<const CompoundEstimator&>(*thin.estimator).model();
    CHECK(m4.pooled_readout_record.parameters.at("bandwidth") == h);  // tuned on every frame
    auto rows_of = [](const Regressor& r) {
      StateArchive a;
      r.save(a);
      return a.get_matrix("X").rows();
    };
    CHECK(rows_of(*m4.pooled_readout) == (rows_of(*model.pooled_readout) + 3) / 4);
    CHECK(rows_of(*m4.manifolds[0].pose_readout) == (rows_of(*model.manifolds[0].pose_readout) + 3) / 4);
  }
  SECTION("the pooled readout needs sensors-only readouts") {
    Config config = Config::from_string(synthetic_set::config_text(), "synthetic.ini");
    config.set_override("pose_readout.plugin=nadaraya_watson");
    config.set_override("train.readout_bandwidth=pooled");
    CHECK_THROWS_WITH(TrainOptions::from(section_values(config, train_section())),
                      Catch::Contains("[train] readout_bandwidth = pooled: expected readout_inputs = sensors"));
  }
}

TEST_CASE("pose_smoothing blends the output pose with the previous output and nothing else", "[model]") {
  auto& compound = dynamic_cast<CompoundEstimator&>(*trained("compound").estimator);
  const TrackerOptions stored = compound.options();
  REQUIRE(stored.smoothness_weight == 0);  // so the output does not feed back into the weights
  const Eigen::MatrixXd s = synthetic_set::test_stream(50);
  TrackerOptions smooth = stored;
  smooth.pose_smoothing = 0.4;
  const auto raw = run(compound, s, 4);
  compound.set_options(smooth);
  const auto out = run(compound, s, 4);
  compound.set_options(stored);
  CHECK(out[0].pose == raw[0].pose);  // nothing to blend with at the first frame
  double worst = 0;
  for (std::size_t f = 1; f < out.size(); ++f) {
    REQUIRE(out[f].activity == raw[f].activity);
    const Eigen::VectorXd expected = 0.4 * out[f - 1].pose + 0.6 * raw[f].pose;
    worst = std::max(worst, (out[f].pose - expected).cwiseAbs().maxCoeff());
  }
  CHECK(worst < 1e-12);
  smooth.pose_smoothing = 1;
  CHECK_THROWS_WITH(smooth.validate(), Catch::Contains("parameter 'pose_smoothing' in [tracker]: expected a value in [0, 1)"));
}

TEST_CASE("readout_bayes sums over every activity in one pass: readout_min_mass plays no part", "[model]") {
  const Trained& t = trained("compound", pooled_readout());
  auto& compound = dynamic_cast<CompoundEstimator&>(*t.estimator);
  TrackerOptions o = compound.options();
  o.pose_estimate = TrackerOptions::PoseEstimate::ReadoutBayes;
  o.readout_prior_blend = 0;  // the filter's mass alone: activities without particles weigh ~0
  o.readout_min_mass = 0;
  compound.set_options(o);
  const Eigen::MatrixXd s = synthetic_set::test_stream(60);
  const auto all = run(compound, s, 1);
  o.readout_min_mass = 0.99;  // would leave out every activity but the heaviest in readout_mixture
  compound.set_options(o);
  const auto thresholded = run(compound, s, 1);
  REQUIRE(all.size() == thresholded.size());
  for (std::size_t f = 0; f < all.size(); ++f) {
    REQUIRE(all[f].pose.allFinite());
    REQUIRE(all[f].pose == thresholded[f].pose);
  }
}

TEST_CASE("readout_bayes on a model without a pooled readout says how to train one", "[model]") {
  // Per-activity readouts with their own bandwidths: no grouped pooled readout in the model.
  const Trained& t = trained("compound", {"pose_readout.plugin=nadaraya_watson", "train.readout_inputs=sensors"});
  auto& compound = dynamic_cast<CompoundEstimator&>(*t.estimator);
  REQUIRE_FALSE(compound.model().pooled_readout);
  TrackerOptions o = compound.options();
  o.pose_estimate = TrackerOptions::PoseEstimate::ReadoutBayes;
  CHECK_THROWS_WITH(compound.set_options(o), Catch::Contains("has no pooled readout") &&
                                                 Catch::Contains("[train] readout_bandwidth = pooled"));
  o.pose_estimate = TrackerOptions::PoseEstimate::Readout;  // the per-activity readouts serve this one
  CHECK_NOTHROW(compound.set_options(o));
}

TEST_CASE("observation history and the activity HMM, online and offline", "[model]") {
  const Trained& t = trained("compound", pooled_readout({"train.readout_history=0,-2"}));
  auto& compound = dynamic_cast<CompoundEstimator&>(*t.estimator);
  const CompoundModel& model = compound.model();
  REQUIRE(model.pooled_readout);
  CHECK(model.readout_history.to_string() == "0,-2");
  CHECK(model.pooled_readout->input_dim() == 2 * model.sensor_dim);  // [s_t, s_t-2]
  REQUIRE(model.pooled_group_rows.size() == 2);
  CHECK(model.pooled_group_rows.sum() > 0);

  std::vector<int> truth;
  const Eigen::MatrixXd s = synthetic_set::test_stream(60, &truth);
  const Eigen::MatrixXd y = synthetic_set::test_poses(60);
  TrackerOptions o = compound.options();
  o.pose_estimate = TrackerOptions::PoseEstimate::ReadoutBayes;
  o.activity_model = TrackerOptions::ActivityModel::Hmm;
  o.readout_prior_blend = 0.2;
  o.pose_smoothing = 0.3;
  compound.set_options(o);
  CHECK(compound.causal());
  auto score = [&](const std::vector<FrameEstimate>& est, double* pose_error) {
    int right = 0;
    double err = 0;
    for (std::size_t f = 0; f < est.size(); ++f) {
      right += est[f].activity == truth[f];
      err += (est[f].pose.transpose() - y.row(static_cast<Eigen::Index>(f))).norm();
      REQUIRE(est[f].pose.allFinite());
      CHECK(est[f].confidence >= 0);
      CHECK(est[f].confidence <= 1);
    }
    *pose_error = err / static_cast<double>(est.size());
    return static_cast<double>(right) / static_cast<double>(est.size());
  };
  const auto online = run(compound, s, 3);
  CHECK(run(compound, s, 3).back().pose == online.back().pose);  // deterministic for a seed
  std::vector<FrameEstimate> batch;
  compound.estimate_sequence(s, 3, batch);  // online mode: estimate_sequence is the step loop
  for (std::size_t f = 0; f < batch.size(); ++f) {
    CHECK(batch[f].activity == online[f].activity);
    CHECK(batch[f].pose == online[f].pose);
  }
  double online_pose = 0, offline_pose = 0;
  const double online_class = score(online, &online_pose);
  CHECK(online_class > 0.8);

  o.mode = TrackerOptions::Mode::Offline;
  compound.set_options(o);
  CHECK_FALSE(compound.causal());
  FrameEstimate e;
  CHECK_THROWS_WITH(compound.step(s.row(0).transpose(), e), Catch::Contains("mode = offline"));
  std::vector<FrameEstimate> offline, again;
  compound.estimate_sequence(s, 3, offline);
  compound.estimate_sequence(s, 3, again);
  REQUIRE(offline.size() == static_cast<std::size_t>(s.rows()));
  for (std::size_t f = 0; f < offline.size(); ++f) {  // deterministic for a seed
    CHECK(again[f].activity == offline[f].activity);
    CHECK(again[f].pose == offline[f].pose);
    CHECK(offline[f].latent.size() == model.manifolds[static_cast<std::size_t>(offline[f].activity)].latent_dim);
  }
  const double offline_class = score(offline, &offline_pose);
  INFO("classification online " << online_class << ", offline " << offline_class << "; pose error online "
                                << online_pose << ", offline " << offline_pose);
  CHECK(offline_class >= online_class);  // the smoother sees the whole switch
  CHECK(offline_pose <= online_pose * 1.02);

  SECTION("the HMM needs the pooled readout") {
    TrackerOptions bad = o;
    bad.pose_estimate = TrackerOptions::PoseEstimate::ReadoutMixture;
    CHECK_THROWS_WITH(bad.validate(), Catch::Contains("activity_model = hmm: needs pose_estimate = readout_bayes"));
  }
}

namespace {
// The estimator's options with the activity HMM over the pooled readout (pose_estimate =
// readout_bayes), the given evidence weights and no self-calibration.
TrackerOptions hmm_options(const CompoundEstimator& compound, double evidence_weight, double filter_weight) {
  TrackerOptions o = compound.options();
  o.pose_estimate = TrackerOptions::PoseEstimate::ReadoutBayes;
  o.activity_model = TrackerOptions::ActivityModel::Hmm;
  o.hmm_evidence_weight = evidence_weight;
  o.hmm_filter_weight = filter_weight;
  o.self_calibration = TrackerOptions::SelfCalibration::None;
  return o;
}
}  // namespace

// hmm_evidence_weight = 0 means the HMM hears the filter's particle mass alone. The density term
// must then vanish, not become 0 * log 0 = NaN for an activity whose kernels are all cut off near
// the feature: the evidence floor turned that NaN into -30 nats, a hidden density gate that
// excluded such activities whatever their particle mass.
TEST_CASE("activity_model = hmm with hmm_evidence_weight = 0 reads the particle mass alone", "[model]") {
  const Trained& t = trained("compound", pooled_readout());
  auto& compound = dynamic_cast<CompoundEstimator&>(*t.estimator);
  TrackerOptions o = hmm_options(compound, 0, 1);
  o.validate();
  {
    TrackerOptions deaf = o;  // no evidence at all: refused, not a constant activity
    deaf.hmm_filter_weight = 0;
    CHECK_THROWS_WITH(deaf.validate(), Catch::Contains("hmm_evidence_weight and hmm_filter_weight are all 0") &&
                                           Catch::Contains("retrain"));
    deaf.activity_model = TrackerOptions::ActivityModel::Bank;  // the bank hears its filters' likelihoods
    deaf.bank_evidence_weight = 0.3;
    CHECK_NOTHROW(deaf.validate());
    deaf.bank_evidence_weight = 0;
    CHECK_THROWS_WITH(deaf.validate(), Catch::Contains("activity_model = bank") &&
                                           Catch::Contains("bank_evidence_weight are all 0"));
  }
  ParticleFilter filter(std::shared_ptr<const CompoundModel>(&compound.model(), [](const CompoundModel*) {}), o);
  const int m = static_cast<int>(compound.model().manifolds.size());
  // The test stream, then the same frames pushed far outside one activity's sensor range, where
  // the kd-tree cuts off every kernel of at least one activity.
  const Eigen::MatrixXd s = synthetic_set::test_stream(40);
  Eigen::MatrixXd stream(2 * s.rows(), s.cols());
  stream << s, s.array() + 60.0;
  filter.reset(5);
  FrameEstimate e;
  int cut_off = 0;
  for (Eigen::Index f = 0; f < stream.rows(); ++f) {
    filter.step(stream.row(f).transpose(), e);
    const auto& frame = filter.hmm_frame();
    for (int a = 0; a < m; ++a) cut_off += !std::isfinite(frame.log_mass[a]);
    // evidence = log(mass + 1e-3): finite for every activity, and the masses sum to 1.
    REQUIRE(frame.evidence.allFinite());
    CHECK(frame.evidence.array().exp().sum() == Approx(1.0 + m * 1e-3).epsilon(1e-9));
  }
  CHECK(cut_off > 0);  // the case the floor used to turn into a gate did occur
}

// [train] evidence_history: a second, density-only grouped kernel sum on its own history is the
// HMM's density evidence; the pose still reads the pooled readout at s_t.
// A model and its reloaded copy track `s` alike under options `o` (seed 7): the same activity and
// pose on every frame.
void same_run(CompoundEstimator& a, CompoundEstimator& b, const TrackerOptions& o, const Eigen::MatrixXd& s) {
  a.set_options(o);
  b.set_options(o);
  const auto x = run(a, s, 7), y = run(b, s, 7);
  REQUIRE(x.size() == y.size());
  for (std::size_t f = 0; f < x.size(); ++f) {
    CHECK(x[f].activity == y[f].activity);
    CHECK(x[f].pose == y[f].pose);
  }
}

TEST_CASE("an evidence density on its own history is the HMM's density evidence, the pose reads s_t", "[model]") {
  SECTION("refused where it cannot work, before any training") {
    Config config = Config::from_string(synthetic_set::config_text(), "synthetic.ini");
    config.set_override("train.evidence_history=0,d4");
    CHECK_THROWS_WITH(EngineOptions::from(config), Catch::Contains("[train] evidence_history = 0,d4") &&
                                                       Catch::Contains("needs readout_bandwidth = pooled"));
    Config future = Config::from_string(synthetic_set::config_text(), "synthetic.ini");
    for (const auto& ov : pooled_readout({"train.evidence_history=0,3"})) future.set_override(ov);
    CHECK_THROWS_WITH(EngineOptions::from(future), Catch::Contains("reads 3 future frames") &&
                                                       Catch::Contains("causal offsets"));
    Config same = Config::from_string(synthetic_set::config_text(), "synthetic.ini");
    for (const auto& ov : pooled_readout({"train.evidence_history=0"})) same.set_override(ov);
    CHECK_THROWS_WITH(EngineOptions::from(same), Catch::Contains("is readout_history") &&
                                                     Catch::Contains("leave evidence_history empty"));
    Config reference = Config::from_string(synthetic_set::config_text(), "synthetic.ini");
    for (const auto& ov : pooled_readout({"train.evidence_history=0,d4", "tracker.evidence_calibration=own"}))
      reference.set_override(ov);
    CHECK_THROWS_WITH(EngineOptions::from(reference), Catch::Contains("evidence_calibration = own: needs [train] "
                                                                      "evidence_sensor_readout = true"));
    reference.set_override("tracker.evidence_calibration=shared");
    reference.set_override("tracker.self_calibration=evidence");
    CHECK_THROWS_WITH(EngineOptions::from(reference), Catch::Contains("self_calibration = evidence: needs [train] "
                                                                      "evidence_history"));
    Config orphan = Config::from_string(synthetic_set::config_text(), "synthetic.ini");
    for (const auto& ov : pooled_readout({"train.evidence_frame_step=8"})) orphan.set_override(ov);
    CHECK_THROWS_WITH(EngineOptions::from(orphan), Catch::Contains("evidence_frame_step is set") &&
                                                       Catch::Contains("set [train] evidence_history"));
    // A frame step that leaves an activity without rows is refused at training, naming the activity.
    CHECK_THROWS_WITH(trained("compound", pooled_readout({"train.evidence_history=0,d4", "train.evidence_frame_step=100000"})),
                      Catch::Contains("keeps no complete training row at evidence_frame_step = 100000"));
  }
  const Trained& t = trained("compound", pooled_readout({"train.evidence_history=0,d4", "train.evidence_frame_step=2"}));
  auto& compound = dynamic_cast<CompoundEstimator&>(*t.estimator);
  const CompoundModel& model = compound.model();
  REQUIRE(model.evidence_density);
  CHECK(model.readout_history.to_string() == "0");  // the pose readout keeps s_t
  CHECK(model.evidence_history.to_string() == "0,d4");
  CHECK(model.evidence_density->input_dim() == 2 * model.sensor_dim);
  REQUIRE(model.evidence_group_rows.size() == 2);
  // Every 2nd complete row: about half the pooled readout's rows (readout_frame_step 1).
  CHECK(model.evidence_group_rows.sum() == Approx(model.pooled_group_rows.sum() / 2).margin(2));

  TrackerOptions o = hmm_options(compound, 0.5, 1);
  ParticleFilter filter(std::shared_ptr<const CompoundModel>(&model, [](const CompoundModel*) {}), o);
  const int m = static_cast<int>(model.manifolds.size());
  const Eigen::MatrixXd s = synthetic_set::test_stream(60);
  data::HistoryBuffer history = data::HistoryBuffer::for_recording(model.evidence_history, model.sensor_dim);
  Eigen::VectorXd z(history.feature_dim());
  Eigen::MatrixXd log_mass(1, m), means(m, 1), pooled_mass(1, m), pooled_means(m, model.pooled_output_dim());
  filter.reset(5);
  FrameEstimate e;
  double largest_gap = 0, pooled_gap = 0;
  for (Eigen::Index f = 0; f < s.rows(); ++f) {
    filter.step(s.row(f).transpose(), e);
    history.push(s.row(f).transpose(), z);
    model.evidence_density->predict_group_sums(z.transpose(), log_mass, means);
    model.pooled_readout->predict_group_sums(s.row(f), pooled_mass, pooled_means);
    const ParticleFilter::HmmFrame& frame = filter.hmm_frame();
    // The expected evidence: 0.5 (log K_a([s_t, d4]) - log N_a) + log(m_a + 1e-3), floored at the best - 30.
    const Eigen::VectorXd w = (filter.log_weights().array() - filter.log_weights().maxCoeff()).exp().matrix();
    Eigen::VectorXd expect(m), mass = Eigen::VectorXd::Zero(m);
    for (Eigen::Index p = 0; p < w.size(); ++p) mass[filter.particle_manifolds()[static_cast<std::size_t>(p)]] += w[p] / w.sum();
    for (int a = 0; a < m; ++a) {
      expect[a] = 0.5 * (log_mass(0, a) - std::log(model.evidence_group_rows[a])) + std::log(mass[a] + 1e-3);
    }
    const double top = expect.maxCoeff();
    for (int a = 0; a < m; ++a) expect[a] = std::max(expect[a], top - 30);
    largest_gap = std::max(largest_gap, (frame.evidence - expect).cwiseAbs().maxCoeff());
    // The pose's kernel sums are the pooled readout's at s_t, not the evidence density's.
    pooled_gap = std::max(pooled_gap, (frame.log_mass - pooled_mass.row(0).transpose()).cwiseAbs().maxCoeff());
  }
  CHECK(largest_gap < 1e-9);
  CHECK(pooled_gap < 1e-9);

  SECTION("stored and reloaded with the model") {
    const std::string bytes = serialize_model(t.file);
    std::unique_ptr<Estimator> reloaded = load_estimator(parse_model(bytes, "memory.mtm"), registry());
    auto& back = dynamic_cast<CompoundEstimator&>(*reloaded);
    REQUIRE(back.model().evidence_density);
    CHECK(back.model().evidence_history.to_string() == "0,d4");
    CHECK(back.model().evidence_group_rows == model.evidence_group_rows);
    same_run(compound, back, o, s);
  }
  SECTION("the bank's HMM adds the same density term to its filters' likelihoods") {
    TrackerOptions b = o;
    b.activity_model = TrackerOptions::ActivityModel::Bank;
    b.hmm_filter_weight = 0;
    b.bank_evidence_weight = 0.3;
    ParticleFilter bank(std::shared_ptr<const CompoundModel>(&model, [](const CompoundModel*) {}), b);
    data::HistoryBuffer h = data::HistoryBuffer::for_recording(model.evidence_history, model.sensor_dim);
    bank.reset(5);
    double gap = 0;
    for (Eigen::Index f = 0; f < s.rows(); ++f) {
      bank.step(s.row(f).transpose(), e);
      h.push(s.row(f).transpose(), z);
      model.evidence_density->predict_group_sums(z.transpose(), log_mass, means);
      Eigen::VectorXd expect(m);
      for (int a = 0; a < m; ++a)
        expect[a] = 0.3 * bank.bank_log_likelihood()[a] + 0.5 * (log_mass(0, a) - std::log(model.evidence_group_rows[a]));
      const double top = expect.maxCoeff();
      for (int a = 0; a < m; ++a) expect[a] = std::max(expect[a], top - 30);
      gap = std::max(gap, (bank.hmm_frame().evidence - expect).cwiseAbs().maxCoeff());
    }
    CHECK(gap < 1e-9);
  }
  SECTION("a model state whose evidence density disagrees with itself is refused") {
    StateArchive ar;
    model.save(ar);
    ar.put("evidence_density:group_rows", Eigen::MatrixXd::Ones(3, 1));
    CHECK_THROWS_WITH(CompoundModel::load(ar, registry()),
                      Catch::Contains("evidence density") && Catch::Contains("corrupt"));
  }
}

// The readout product's sums at the evidence feature z = [s_t, d]: the pooled readout's kernel at s_t
// times exp(-|d - d_i|^2 / 2h^2) (h: the model's product bandwidth, scale 1), through the capability.
void readout_product_sums(const CompoundModel& model, const Eigen::VectorXd& z, Eigen::MatrixXd& lm, Eigen::MatrixXd& mm,
                          Eigen::MatrixXd& lm2, Eigen::MatrixXd& mm2) {
  const double h = model.readout_product_bandwidth;
  const Eigen::Index ds = model.sensor_dim;
  const ReweightedGroupSums::RowLogWeights w = [&](const std::vector<Eigen::Index>& rows, const std::vector<double>&,
                                                   std::vector<double>& out) {
    out.resize(rows.size());
    for (std::size_t k = 0; k < rows.size(); ++k)
      out[k] = -0.5 * (model.readout_product_features.col(rows[k]) - z.tail(ds)).squaredNorm() / (h * h);
  };
  const auto* reweighted = capability<ReweightedGroupSums>(*model.pooled_readout);
  REQUIRE(reweighted);
  reweighted->predict_group_sums_reweighted(z.head(ds).transpose(), w, lm, mm, lm2, mm2, {}, {});
}

// The readout product ([train] readout_product): every pooled readout row carries the evidence
// feature's items after the readout's (here d4, the direction of the last 4 frames' change), so
// the pooled readout's search also gives the sums of its kernel times a Gaussian kernel on them.
// [tracker] pose_kernel = product reads the pose from those sums (the activity is untouched);
// [train] evidence_kernel = product makes them the activity's density.
TEST_CASE("the readout product: each readout row's direction, the pose and the evidence from one search", "[model]") {
  SECTION("refused where it cannot work, before any training") {
    auto refused = [](const std::vector<std::string>& more, const std::string& text) {
      Config config = Config::from_string(synthetic_set::config_text(), "synthetic.ini");
      for (const auto& ov : pooled_readout(more)) config.set_override(ov);
      CHECK_THROWS_WITH(EngineOptions::from(config), Catch::Contains(text));
    };
    refused({"train.readout_product=true"}, "readout_product = true: there is no evidence history");
    refused({"train.readout_history=0,-2", "train.evidence_history=0,d4", "train.readout_product=true"},
            "must begin with readout_history's items (0,-2)");
    refused({"train.evidence_history=0,d4", "train.evidence_kernel=product", "train.evidence_frame_step=2"},
            "evidence_frame_step has nothing to set");
    refused({"train.evidence_history=0,d4", "tracker.pose_kernel=product"},
            "pose_kernel = product: needs the readout product");
    refused({"train.evidence_history=0,d4", "train.evidence_kernel=product", "tracker.evidence_calibration=own"},
            "evidence_calibration = own: with [train] evidence_kernel = product");
  }
  const Trained& t =
      trained("compound", pooled_readout({"train.evidence_history=0,d4", "train.readout_product=true"}));
  auto& compound = dynamic_cast<CompoundEstimator&>(*t.estimator);
  const CompoundModel& model = compound.model();
  REQUIRE(model.has_readout_product());
  REQUIRE(model.evidence_density);  // evidence_kernel = density (the default) still has its own
  CHECK_FALSE(model.evidence_product);
  const auto* reweighted = capability<ReweightedGroupSums>(*model.pooled_readout);
  REQUIRE(reweighted);
  REQUIRE(model.readout_product_features.rows() == model.sensor_dim);
  REQUIRE(model.readout_product_features.cols() == reweighted->training_rows());
  CHECK(model.readout_product_bandwidth > 0);
  CHECK(model.readout_product_group_rows.sum() == Approx(model.pooled_group_rows.sum()));

  SECTION("each readout row carries the direction of its own training frame") {
    // Query the pooled readout at a training frame's reading: the row at distance 0 is that frame,
    // and its stored feature must be the frame's d4.
    const TrainingSet set = synthetic_set::training_set();
    int checked = 0;
    for (const data::Recording& rec : set.recordings) {
      const Eigen::MatrixXd f = model.evidence_history.features(rec.sensors);
      for (Eigen::Index i = 5; i < f.rows(); i += 37) {
        Eigen::Index hit = -1;
        const ReweightedGroupSums::RowLogWeights find = [&](const std::vector<Eigen::Index>& rows,
                                                            const std::vector<double>& u2, std::vector<double>& w) {
          w.assign(rows.size(), 0.0);
          for (std::size_t k = 0; k < rows.size(); ++k)
            if (u2[k] < 1e-18) hit = rows[k];
        };
        const int m = static_cast<int>(model.manifolds.size());
        Eigen::MatrixXd lm(1, m), mm(m, model.pooled_output_dim()), lm2(1, m), mm2(m, model.pooled_output_dim());
        reweighted->predict_group_sums_reweighted(f.row(i).head(model.sensor_dim), find, lm, mm, lm2, mm2, {}, {});
        REQUIRE(hit >= 0);
        CHECK((model.readout_product_features.col(hit) - f.row(i).tail(model.sensor_dim).transpose()).cwiseAbs().maxCoeff() <
              1e-12);
        ++checked;
      }
    }
    CHECK(checked > 10);
  }

  const int m = static_cast<int>(model.manifolds.size());
  const Eigen::MatrixXd s = synthetic_set::test_stream(60);
  TrackerOptions readout = hmm_options(compound, 0.5, 1);
  TrackerOptions product = readout;
  product.pose_kernel = TrackerOptions::PoseKernel::Product;
  const auto shared_model = std::shared_ptr<const CompoundModel>(&model, [](const CompoundModel*) {});

  SECTION("pose_kernel = product: the pose reads the product's sums, the activity is the readout kernel's") {
    ParticleFilter a(shared_model, readout), b(shared_model, product);
    a.reset(5);
    b.reset(5);
    data::HistoryBuffer history = data::HistoryBuffer::for_recording(model.evidence_history, model.sensor_dim);
    Eigen::VectorXd z(history.feature_dim());
    Eigen::MatrixXd lm(1, m), mm(m, model.pooled_output_dim()), lm2(1, m), mm2(m, model.pooled_output_dim());
    FrameEstimate ea, eb;
    double sums_gap = 0, pose_diff = 0;
    int same_activity = 0;
    for (Eigen::Index f = 0; f < s.rows(); ++f) {
      a.step(s.row(f).transpose(), ea);
      b.step(s.row(f).transpose(), eb);
      history.push(s.row(f).transpose(), z);
      readout_product_sums(model, z, lm, mm, lm2, mm2);
      const ParticleFilter::HmmFrame& frame = b.hmm_frame();
      REQUIRE(frame.product);
      sums_gap = std::max(sums_gap, (frame.product_log_mass - lm2.row(0).transpose()).cwiseAbs().maxCoeff());
      sums_gap = std::max(sums_gap, (frame.log_mass - lm.row(0).transpose()).cwiseAbs().maxCoeff());
      for (int g = 0; g < m; ++g)
        if (std::isfinite(lm2(0, g)))
          sums_gap = std::max(sums_gap, (frame.product_means.row(g).head(model.pose_dim) - mm2.row(g).head(model.pose_dim))
                                            .cwiseAbs()
                                            .maxCoeff());
      // The pose mixes the product's group means; the readout-kernel tracker's frame (same
      // particles, same evidence) its own.
      Eigen::VectorXd pose(model.pose_dim), plain_pose(model.pose_dim);
      b.combine_groups(Eigen::VectorXd::Constant(m, 1.0 / m), frame, pose);
      CHECK_FALSE(a.hmm_frame().product);
      a.combine_groups(Eigen::VectorXd::Constant(m, 1.0 / m), a.hmm_frame(), plain_pose);
      REQUIRE(pose.allFinite());
      REQUIRE(plain_pose.allFinite());
      pose_diff = std::max(pose_diff, (pose - plain_pose).cwiseAbs().maxCoeff());
      // The same readout sums in both (the calibration reference's); the product frame's pose
      // columns of them are not computed.
      sums_gap = std::max(sums_gap, (frame.log_mass - a.hmm_frame().log_mass).cwiseAbs().maxCoeff());
      same_activity += ea.activity == eb.activity;
    }
    CHECK(sums_gap < 1e-9);
    CHECK(pose_diff > 1e-6);  // the direction kernel does change the pose
    // Same particles, same evidence, same calibration: the same activity on every frame.
    CHECK(same_activity == s.rows());
  }

  SECTION("missing cells: imputed, the pose still reads the product; unfilled (fallback), the frame's pose is f_x->y") {
    Eigen::MatrixXd holes = s;
    for (Eigen::Index f = 10; f < s.rows(); f += 9) holes(f, f % holes.cols()) = std::numeric_limits<double>::quiet_NaN();
    for (const auto mode : {TrackerOptions::MissingValues::Impute, TrackerOptions::MissingValues::Fallback}) {
      TrackerOptions o = product;
      o.missing_values = mode;
      ParticleFilter filter(shared_model, o);
      filter.reset(3);
      FrameEstimate e;
      int with_product = 0;
      for (Eigen::Index f = 0; f < holes.rows(); ++f) {
        filter.step(holes.row(f).transpose(), e);
        REQUIRE(e.pose.allFinite());
        with_product += filter.hmm_frame().product;
        // A frame whose feature was not filled reads no group sums, so no product either.
        if (!filter.hmm_frame().complete) CHECK_FALSE(filter.hmm_frame().product);
      }
      if (mode == TrackerOptions::MissingValues::Impute) CHECK(with_product == holes.rows());
      else CHECK(with_product < holes.rows());
    }
  }

  SECTION("stored and reloaded with the model; a corrupt product is refused") {
    const std::string bytes = serialize_model(t.file);
    std::unique_ptr<Estimator> reloaded = load_estimator(parse_model(bytes, "memory.mtm"), registry());
    auto& back = dynamic_cast<CompoundEstimator&>(*reloaded);
    REQUIRE(back.model().has_readout_product());
    CHECK(back.model().readout_product_features.isApprox(model.readout_product_features));
    CHECK(back.model().readout_product_bandwidth == model.readout_product_bandwidth);
    same_run(compound, back, product, s);
    StateArchive ar;
    model.save(ar);
    ar.put("readout_product:features", Eigen::MatrixXd::Zero(model.sensor_dim, 3));
    CHECK_THROWS_WITH(CompoundModel::load(ar, registry()), Catch::Contains("readout_product:features are") &&
                                                               Catch::Contains("x 3, expected") && Catch::Contains("corrupt"));
    Eigen::MatrixXd inf = model.readout_product_features;
    inf(0, 1) = std::numeric_limits<double>::infinity();
    ar.put("readout_product:features", inf);
    CHECK_THROWS_WITH(CompoundModel::load(ar, registry()), Catch::Contains("infinite value"));
    ar.put("readout_product:features", model.readout_product_features);
    ar.put("readout_product:bandwidth", 0.0);
    CHECK_THROWS_WITH(CompoundModel::load(ar, registry()), Catch::Contains("readout_product:bandwidth is"));
    ar.put("readout_product:bandwidth", model.readout_product_bandwidth);
    ar.put("readout_product:group_rows", Eigen::MatrixXd::Ones(5, 1));
    CHECK_THROWS_WITH(CompoundModel::load(ar, registry()), Catch::Contains("readout_product:group_rows has 5 entries"));
    // (Found by fuzz_model: a label too large for an int was cast, undefined behaviour.)
    StateArchive labels;
    model.save(labels);
    labels.put("manifold.0.activity_train", Eigen::MatrixXd::Constant(3, 1, 6.3e100));
    CHECK_THROWS_WITH(CompoundModel::load(labels, registry()),
                      Catch::Contains("manifold.0.activity_train") && Catch::Contains("activity numbers 0..1"));
  }

  SECTION("pose_kernel = product is refused where the HMM's sums are not read, or the model has no product") {
    TrackerOptions particles = product;
    particles.activity_model = TrackerOptions::ActivityModel::Particles;
    CHECK_THROWS_WITH(ParticleFilter(shared_model, particles), Catch::Contains("pose_kernel = product") &&
                                                                   Catch::Contains("needs activity_model = hmm"));
    const Trained& plain = trained("compound", pooled_readout({"train.evidence_history=0,d4"}));
    const CompoundModel& pm = dynamic_cast<CompoundEstimator&>(*plain.estimator).model();
    CHECK_FALSE(pm.has_readout_product());
    CHECK_THROWS_WITH(ParticleFilter(std::shared_ptr<const CompoundModel>(&pm, [](const CompoundModel*) {}), product),
                      Catch::Contains("the model has no readout product"));
  }

  SECTION("evidence_kernel = product: the activity's density is the product's") {
    const Trained& tp = trained("compound", pooled_readout({"train.evidence_history=0,d4", "train.evidence_kernel=product"}));
    const CompoundModel& pm = dynamic_cast<CompoundEstimator&>(*tp.estimator).model();
    REQUIRE(pm.evidence_product);
    CHECK_FALSE(pm.evidence_density);
    CHECK(pm.evidence_group_rows == pm.readout_product_group_rows);
    ParticleFilter filter(std::shared_ptr<const CompoundModel>(&pm, [](const CompoundModel*) {}), readout);
    filter.reset(5);
    data::HistoryBuffer history = data::HistoryBuffer::for_recording(pm.evidence_history, pm.sensor_dim);
    Eigen::VectorXd z(history.feature_dim());
    Eigen::MatrixXd lm(1, m), mm(m, pm.pooled_output_dim()), lm2(1, m), mm2(m, pm.pooled_output_dim());
    FrameEstimate e;
    double gap = 0;
    for (Eigen::Index f = 0; f < s.rows(); ++f) {
      filter.step(s.row(f).transpose(), e);
      history.push(s.row(f).transpose(), z);
      readout_product_sums(pm, z, lm, mm, lm2, mm2);
      const Eigen::VectorXd wts = (filter.log_weights().array() - filter.log_weights().maxCoeff()).exp().matrix();
      Eigen::VectorXd expect(m), mass = Eigen::VectorXd::Zero(m);
      for (Eigen::Index p = 0; p < wts.size(); ++p)
        mass[filter.particle_manifolds()[static_cast<std::size_t>(p)]] += wts[p] / wts.sum();
      for (int a = 0; a < m; ++a)
        expect[a] = 0.5 * (lm2(0, a) - std::log(pm.evidence_group_rows[a])) + std::log(mass[a] + 1e-3);
      const double top = expect.maxCoeff();
      for (int a = 0; a < m; ++a) expect[a] = std::max(expect[a], top - 30);
      gap = std::max(gap, (filter.hmm_frame().evidence - expect).cwiseAbs().maxCoeff());
    }
    CHECK(gap < 1e-9);
    TrackerOptions own = readout;
    own.evidence_calibration = TrackerOptions::EvidenceCalibration::Own;
    CHECK_THROWS_WITH(ParticleFilter(std::shared_ptr<const CompoundModel>(&pm, [](const CompoundModel*) {}), own),
                      Catch::Contains("evidence_calibration = own"));
  }
}

// A centred readout history ([train] readout_history with positive offsets) makes an offline-only
// model: the offline pass reads the future frames from the recorded sequence, online use is refused.
TEST_CASE("a readout history with future frames tracks recorded sequences only, and reads their future", "[model]") {
  // Refused when read, before any training: the config must say mode = offline.
  {
    Config config = Config::from_string(synthetic_set::config_text(), "synthetic.ini");
    for (const auto& ov : pooled_readout({"train.readout_history=-3,0,3"})) config.set_override(ov);
    CHECK_THROWS_WITH(EngineOptions::from(config), Catch::Contains("[train] readout_history = -3,0,3 reads 3 future "
                                                                   "frames") &&
                                                       Catch::Contains("set [tracker] mode = offline"));
  }
  const Trained& t = trained("compound", pooled_readout({"train.readout_history=-3,0,3", "tracker.mode=offline"}));
  auto& compound = dynamic_cast<CompoundEstimator&>(*t.estimator);
  REQUIRE(compound.model().readout_history.to_string() == "-3,0,3");
  REQUIRE(compound.model().pooled_readout->input_dim() == 3 * compound.model().sensor_dim);
  TrackerOptions o = compound.options();
  o.pose_estimate = TrackerOptions::PoseEstimate::ReadoutBayes;
  o.activity_model = TrackerOptions::ActivityModel::Hmm;
  o.mode = TrackerOptions::Mode::Online;
  CHECK_THROWS_WITH(compound.set_options(o), Catch::Contains("reads 3 future frames") &&
                                                 Catch::Contains("mode = offline"));
  o.mode = TrackerOptions::Mode::Offline;
  for (const auto calibration : {TrackerOptions::SelfCalibration::None, TrackerOptions::SelfCalibration::Filter}) {
    o.self_calibration = calibration;
    compound.set_options(o);
    // Two recordings equal up to frame 10 and different after it: a causal feature would give
    // frames 0-10 the same estimates; this one sees frame t+3.
    const Eigen::MatrixXd s = synthetic_set::test_stream(60);
    Eigen::MatrixXd other = s;
    other.bottomRows(s.rows() - 11) = s.bottomRows(s.rows() - 11).colwise().reverse();
    std::vector<FrameEstimate> a, b, again;
    compound.estimate_sequence(s, 2, a);
    compound.estimate_sequence(other, 2, b);
    compound.estimate_sequence(s, 2, again);
    REQUIRE(a.size() == static_cast<std::size_t>(s.rows()));
    for (std::size_t f = 0; f < a.size(); ++f) {
      REQUIRE(a[f].pose.allFinite());
      CHECK(again[f].pose == a[f].pose);  // deterministic; the sequence of the pass before is not read
    }
    CHECK(a[7].pose == b[7].pose);   // frame 7 reads frames 4..10: the same in both
    CHECK(a[8].pose != b[8].pose);   // frame 8 reads frame 11
    // The last frames read the last one (edges clamped), no frame beyond the sequence.
    CHECK(a.back().pose.allFinite());
  }
  // The filter itself refuses to step past the sequence it was given.
  ParticleFilter filter(std::shared_ptr<const CompoundModel>(&compound.model(), [](const CompoundModel*) {}), o);
  const Eigen::MatrixXd s = synthetic_set::test_stream(3);
  filter.set_lookahead(s.topRows(2));
  filter.reset(1);
  FrameEstimate e;
  filter.step(s.row(0).transpose(), e);
  filter.step(s.row(1).transpose(), e);
  CHECK_THROWS_WITH(filter.step(s.row(2).transpose(), e), Catch::Contains("not in the sequence given to set_lookahead"));
}

// Online self-calibration ([tracker] self_calibration, issue 10): a constant offset on every
// sensor column of the test stream, as a remounted sensor would carry, is estimated as the stream
// goes and removed; the sensor readout is the kernel regression of s_t it claims to be.
TEST_CASE("self_calibration = readout estimates a constant sensor offset and removes it", "[model][calibration]") {
  const Trained& t = trained("compound", pooled_readout({"train.sensor_readout=true", "train.readout_history=0,-2"}));
  auto& compound = dynamic_cast<CompoundEstimator&>(*t.estimator);
  const CompoundModel& model = compound.model();
  REQUIRE(model.pooled_sensor_outputs);
  REQUIRE(model.pooled_readout->output_dim() == model.pose_dim + model.sensor_dim);  // [y, s_t]
  CHECK(model.pooled_output_dim() == 10);
  // With uniform activity weights the sensor columns are the kernel-weighted mean of the training
  // s_t (the bandwidth is tuned on the pose alone, as without them): close to the frame's own
  // reading, which it holds with the largest weight; the pose columns are unchanged.
  {
    const Trained& plain = trained("compound", pooled_readout({"train.readout_history=0,-2"}));
    const CompoundModel& without = dynamic_cast<const CompoundEstimator&>(*plain.estimator).model();
    CHECK(without.pooled_readout_record.parameters.at("bandwidth") == model.pooled_readout_record.parameters.at("bandwidth"));
    const TrainingSet set = synthetic_set::training_set();
    const Eigen::MatrixXd f = model.readout_history.features(set.recordings[0].sensors).bottomRows(50);
    const Eigen::VectorXd uniform = Eigen::VectorXd::Ones(2);
    Eigen::MatrixXd both(50, 10), pose_only(50, 6);
    model.pooled_readout->predict_grouped(f, uniform, both);
    without.pooled_readout->predict_grouped(f, uniform, pose_only);
    CHECK((both.leftCols(6) - pose_only).cwiseAbs().maxCoeff() < 1e-9);
    CHECK((both.rightCols(4) - set.recordings[0].sensors.bottomRows(50)).cwiseAbs().maxCoeff() < 2.0);  // sensors span +-40
  }

  const int frames = 200;
  const Eigen::MatrixXd clean = synthetic_set::test_stream(frames);
  const Eigen::MatrixXd y = synthetic_set::test_poses(frames);
  const Eigen::RowVector4d offset(6.0, -5.0, 4.0, -6.0);
  const Eigen::MatrixXd shifted = clean.rowwise() + offset;
  TrackerOptions o = compound.options();  // (the cached estimator keeps what a section set)
  o.pose_estimate = TrackerOptions::PoseEstimate::ReadoutBayes;
  o.activity_model = TrackerOptions::ActivityModel::Hmm;
  o.mode = TrackerOptions::Mode::Online;
  o.self_calibration = TrackerOptions::SelfCalibration::None;
  // A long memory and no shrinkage: the estimate should approach the offset itself.
  o.self_calibration_halflife = 100;
  o.self_calibration_prior = 0;
  const auto pose_error = [&](const std::vector<FrameEstimate>& est, Eigen::Index from) {
    double e = 0;
    for (Eigen::Index f = from; f < y.rows(); ++f) e += (est[static_cast<std::size_t>(f)].pose.transpose() - y.row(f)).norm();
    return e / static_cast<double>(y.rows() - from);
  };
  compound.set_options(o);
  const double raw = pose_error(run(compound, shifted, 4), frames / 2);
  CHECK(compound.filter().sensor_offsets().isZero(0));  // none: nothing is estimated
  const double clean_error = pose_error(run(compound, clean, 4), frames / 2);

  o.self_calibration = TrackerOptions::SelfCalibration::Readout;
  compound.set_options(o);
  const auto calibrated = run(compound, shifted, 4);
  const Eigen::VectorXd b = compound.filter().sensor_offsets();
  const double fixed = pose_error(calibrated, frames / 2);
  INFO("offset " << offset << ", estimated " << b.transpose() << "; pose error (second half) raw " << raw
                 << ", self-calibrated " << fixed << ", clean " << clean_error);
  for (int j = 0; j < 4; ++j) CHECK(std::abs(b[j] - offset[j]) < 0.3 * std::abs(offset[j]));
  CHECK(fixed < raw);
  // The offsets a variant of o estimates on the shifted stream (o is restored afterwards).
  const auto offsets_with = [&](TrackerOptions variant) {
    compound.set_options(variant);
    run(compound, shifted, 4);
    const Eigen::VectorXd estimated = compound.filter().sensor_offsets();
    compound.set_options(o);
    return estimated;
  };
  // The filter's own predictive mean as the reference: coarser, but the same sign on every column.
  TrackerOptions f = o;
  f.self_calibration = TrackerOptions::SelfCalibration::Filter;
  const Eigen::VectorXd bf = offsets_with(f);
  // The vote (activity_model = particles) reads the same reference from the pose's group sums.
  TrackerOptions v = o;
  v.activity_model = TrackerOptions::ActivityModel::Particles;
  const Eigen::VectorXd bv = offsets_with(v);
  INFO("filter reference: estimated " << bf.transpose() << "; vote: estimated " << bv.transpose());
  for (int j = 0; j < 4; ++j) {
    CHECK(bf[j] * offset[j] > 0);
    CHECK(std::abs(bv[j] - offset[j]) < 0.3 * std::abs(offset[j]));
  }
  // Deterministic for a seed, and a reset forgets the offsets.
  CHECK(run(compound, shifted, 4).back().pose == calibrated.back().pose);
  compound.reset(4);
  CHECK(compound.filter().sensor_offsets().isZero(0));

  SECTION("offline, the forward pass calibrates the same way") {
    o.mode = TrackerOptions::Mode::Offline;
    compound.set_options(o);
    std::vector<FrameEstimate> offline;
    compound.estimate_sequence(shifted, 4, offline);
    CHECK(pose_error(offline, frames / 2) < raw);
  }
  SECTION("a model without a sensor readout, or a pose estimate without the feature, is refused") {
    const Trained& plain = trained("compound", pooled_readout());
    REQUIRE_FALSE(dynamic_cast<const CompoundEstimator&>(*plain.estimator).model().pooled_sensor_outputs);
    CHECK_THROWS_WITH(ParticleFilter(std::make_shared<CompoundModel>(
                                         dynamic_cast<const CompoundEstimator&>(*plain.estimator).model()),
                                     o),
                      Catch::Contains("sensor_readout = true"));
    TrackerOptions latent = o;
    latent.pose_estimate = TrackerOptions::PoseEstimate::Latent;
    latent.activity_model = TrackerOptions::ActivityModel::Particles;
    latent.mode = TrackerOptions::Mode::Online;
    CHECK_THROWS_WITH(ParticleFilter(std::make_shared<CompoundModel>(model), latent),
                      Catch::Contains("self_calibration = readout: needs pose_estimate = readout_bayes"));
    Config config = Config::from_string(synthetic_set::config_text(), "synthetic.ini");
    config.set_override("train.sensor_readout=true");
    CHECK_THROWS_WITH(TrainOptions::from(section_values(config, train_section())),
                      Catch::Contains("sensor_readout = true: needs readout_bandwidth = pooled"));
  }
  SECTION("the sensor columns survive the model file") {
    const ModelFile back = parse_model(serialize_model(t.file), "memory.mtm");
    std::unique_ptr<Estimator> reloaded = load_estimator(back, registry());
    auto& again = dynamic_cast<CompoundEstimator&>(*reloaded);
    REQUIRE(again.model().pooled_sensor_outputs);
    again.set_options(o);
    const auto b2 = run(again, shifted, 4);
    require_identical(calibrated, b2);
  }
}

// Issue 13 reproducers: integers are range-checked in the type they are stored in, and a
// checksum-valid model file with a NaN in a stored matrix is refused.
#include "manitrack/engine/particle_filter.hpp"
#include "manitrack/sdk/plugin.hpp"

// self_calibration = evidence: the reference is the sensor readout of the evidence density on its
// own feature ([train] evidence_sensor_readout), not of the pooled readout.
TEST_CASE("self_calibration = evidence estimates a constant sensor offset from the evidence density", "[model][calibration]") {
  const Trained& t = trained("compound", pooled_readout({"train.evidence_history=0,d4", "train.evidence_sensor_readout=true"}));
  auto& compound = dynamic_cast<CompoundEstimator&>(*t.estimator);
  const CompoundModel& model = compound.model();
  REQUIRE(model.evidence_sensor_outputs);
  REQUIRE(model.evidence_density->output_dim() == model.sensor_dim);  // s_t, not the constant column
  const int frames = 200;
  const Eigen::MatrixXd clean = synthetic_set::test_stream(frames);
  const Eigen::RowVector4d offset(6.0, -5.0, 4.0, -6.0);
  const Eigen::MatrixXd shifted = clean.rowwise() + offset;
  TrackerOptions o = compound.options();
  o.pose_estimate = TrackerOptions::PoseEstimate::ReadoutBayes;
  o.activity_model = TrackerOptions::ActivityModel::Hmm;
  o.hmm_evidence_weight = 1;
  o.hmm_filter_weight = 1;
  o.self_calibration = TrackerOptions::SelfCalibration::Evidence;
  o.self_calibration_halflife = 100;
  o.self_calibration_prior = 0;
  compound.set_options(o);
  run(compound, shifted, 4);
  const Eigen::VectorXd b = compound.filter().sensor_offsets();
  INFO("offset " << offset << ", estimated " << b.transpose());
  for (int j = 0; j < 4; ++j) CHECK(std::abs(b[j] - offset[j]) < 0.3 * std::abs(offset[j]));
  // Refused where the evidence density is not read, or gives no sensor readings.
  TrackerOptions vote = o;
  vote.activity_model = TrackerOptions::ActivityModel::Particles;
  CHECK_THROWS_WITH(compound.set_options(vote), Catch::Contains("self_calibration = evidence") &&
                                                     Catch::Contains("evidence_sensor_readout = true"));
  const Trained& plain = trained("compound", pooled_readout({"train.evidence_history=0,d4"}));
  auto& without = dynamic_cast<CompoundEstimator&>(*plain.estimator);
  CHECK_THROWS_WITH(without.set_options(o), Catch::Contains("self_calibration = evidence"));

  // evidence_calibration = own (default.ini's combination: self_calibration = readout for the
  // filter and the pose): the evidence density reads s - b_e, its own offsets from its sensor
  // readout, while everything else reads s - b.
  const Trained& both = trained("compound", pooled_readout({"train.evidence_history=0,d4", "train.evidence_sensor_readout=true",
                                                           "train.sensor_readout=true"}));
  const CompoundModel& bm = dynamic_cast<const CompoundEstimator&>(*both.estimator).model();
  TrackerOptions own = o;
  own.self_calibration = TrackerOptions::SelfCalibration::Readout;
  own.evidence_calibration = TrackerOptions::EvidenceCalibration::Own;
  ParticleFilter filter(std::shared_ptr<const CompoundModel>(&bm, [](const CompoundModel*) {}), own);
  const int m = static_cast<int>(bm.manifolds.size());
  data::HistoryBuffer h = data::HistoryBuffer::for_recording(bm.evidence_history, bm.sensor_dim);
  Eigen::VectorXd z(h.feature_dim());
  Eigen::MatrixXd log_mass(1, m), means(m, bm.sensor_dim);
  filter.reset(4);
  FrameEstimate e;
  double gap = 0;
  for (Eigen::Index f = 0; f < shifted.rows(); ++f) {
    const Eigen::VectorXd be_before = filter.evidence_sensor_offsets();  // what this frame's evidence removes
    filter.step(shifted.row(f).transpose(), e);
    h.push(shifted.row(f).transpose() - be_before, z);
    bm.evidence_density->predict_group_sums(z.transpose(), log_mass, means);
    const Eigen::VectorXd w = (filter.log_weights().array() - filter.log_weights().maxCoeff()).exp().matrix();
    Eigen::VectorXd expect(m), mass = Eigen::VectorXd::Zero(m);
    for (Eigen::Index p = 0; p < w.size(); ++p) mass[filter.particle_manifolds()[static_cast<std::size_t>(p)]] += w[p] / w.sum();
    for (int a = 0; a < m; ++a)
      expect[a] = (log_mass(0, a) - std::log(bm.evidence_group_rows[a])) + std::log(mass[a] + 1e-3);
    const double top = expect.maxCoeff();
    for (int a = 0; a < m; ++a) expect[a] = std::max(expect[a], top - 30);
    gap = std::max(gap, (filter.hmm_frame().evidence - expect).cwiseAbs().maxCoeff());
  }
  CHECK(gap < 1e-9);
  const Eigen::VectorXd be = filter.evidence_sensor_offsets(), br = filter.sensor_offsets();
  INFO("evidence offsets " << be.transpose() << ", readout offsets " << br.transpose());
  for (int j = 0; j < 4; ++j) {
    CHECK(std::abs(be[j] - offset[j]) < 0.3 * std::abs(offset[j]));
    CHECK(std::abs(br[j] - offset[j]) < 0.3 * std::abs(offset[j]));
  }
  CHECK((be - br).cwiseAbs().maxCoeff() > 1e-6);  // two estimates from two references
  filter.reset(4);
  CHECK(filter.evidence_sensor_offsets().isZero(0));
  // Shared: no second estimate. Where the density is not read (the vote), own has nothing to do.
  TrackerOptions shared = own;
  shared.evidence_calibration = TrackerOptions::EvidenceCalibration::Shared;
  ParticleFilter one(std::shared_ptr<const CompoundModel>(&bm, [](const CompoundModel*) {}), shared);
  one.reset(4);
  for (Eigen::Index f = 0; f < 20; ++f) one.step(shifted.row(f).transpose(), e);
  CHECK(one.evidence_sensor_offsets().isZero(0));
  TrackerOptions moot = own;
  moot.activity_model = TrackerOptions::ActivityModel::Particles;
  CHECK_NOTHROW(ParticleFilter(std::shared_ptr<const CompoundModel>(&bm, [](const CompoundModel*) {}), moot));
  TrackerOptions no_readout = own;  // a model whose evidence density gives no sensor readings
  no_readout.self_calibration = TrackerOptions::SelfCalibration::Filter;
  CHECK_THROWS_WITH(without.set_options(no_readout), Catch::Contains("evidence_calibration = own") &&
                                                         Catch::Contains("evidence_sensor_readout = true"));
  // Stored with the model, and a damaged flag is refused.
  StateArchive ar;
  bm.save(ar);
  CHECK(CompoundModel::load(ar, registry()).evidence_sensor_outputs);
  ar.put("evidence_density:sensor_outputs", static_cast<std::int64_t>(2));
  CHECK_THROWS_WITH(CompoundModel::load(ar, registry()), Catch::Contains("evidence_density:sensor_outputs is 2"));
  compound.set_options(o);
}

TEST_CASE("integer parameters are range-checked as the int they are stored in", "[model][hardening]") {
  // particles = 2^32 + 1 used to become 1 after a 64-bit check and a cast to int.
  CHECK_THROWS_WITH(TrackerOptions::from(resolve_parameters(TrackerOptions::parameters(), {{"particles", "4294967297"}},
                                                            "[tracker] in x.ini")),
                    Catch::Contains("parameter 'particles' in [tracker] in x.ini: expected an integer in [") &&
                        Catch::Contains("2147483647], found 4294967297"));
  // subsample = 2^32 became 0: SIGFPE in the Laplacian Eigenmaps fit.
  for (const char* v : {"4294967296", "4294967297", "0"}) {
    INFO(v);
    CHECK_THROWS_WITH(registry().create<Embedder>("laplacian_eigenmaps", {{"subsample", v}}, "[embedder] in x.ini"),
                      Catch::Contains("'subsample'") &&
                          (Catch::Contains("[1, 2147483647]") || Catch::Contains("expected a value in [1, )")));
  }
  CHECK(registry().create<Embedder>("laplacian_eigenmaps", {{"subsample", "3"}}, "[embedder]") != nullptr);
  // Seeds are unsigned: a negative one is refused, not wrapped.
  CHECK_THROWS_WITH(fold_options(resolve_parameters(data_section().parameters, {{"noise_seed", "-1"}}, "[data]")),
                    Catch::Contains("'noise_seed'") && Catch::Contains("found -1"));
  // Reals are printed exactly and shortest: the default fps is "30" (was "3e+01" from %.1g).
  CHECK(format_real(30) == "30");
  CHECK(format_real(10000) == "10000");
  CHECK(format_real(1e6) == "1e+06");
  CHECK(format_real(0.1) == "0.1");
  CHECK(format_real(1e-6) == "1e-06");
  CHECK(format_real(-250) == "-250");
  CHECK(std::strtod(format_real(0.1 + 0.2).c_str(), nullptr) == 0.1 + 0.2);
  bool fps_found = false;
  for (const auto& spec : data_section().parameters) {
    if (spec.name == "fps") {
      fps_found = true;
      CHECK(spec.default_value == "30");
    }
  }
  CHECK(fps_found);
}

TEST_CASE("a checksum-valid model file with a non-finite number is refused", "[model][hardening]") {
  ModelFile m;
  m.method = "compound";
  m.activities = {"a"};
  m.estimator.plugin = "compound";
  Eigen::MatrixXd sigma = Eigen::MatrixXd::Identity(2, 2);
  m.estimator.put("activity.0.sigma_x", sigma);
  m.estimator.put("empty", Eigen::MatrixXd(0, 3));  // found by fuzz_model: memcpy from an empty matrix's null data()
  CHECK(parse_model(serialize_model(m), "good.mtm").estimator.get_matrix("empty").cols() == 3);
  {
    // 0 x 2^60 holds no bytes but was looped over column by column (found by fuzz_model as a
    // hang): each dimension is bounded by the file size.
    ModelFile wide = m;
    wide.estimator.put("wide", Eigen::MatrixXd(0, Eigen::Index(1) << 60));
    CHECK_THROWS_WITH(parse_model(serialize_model(wide), "wide.mtm"), Catch::Contains("implausible matrix size 0 x"));
  }
  sigma(1, 0) = std::numeric_limits<double>::quiet_NaN();
  m.estimator.put("activity.0.sigma_x", sigma);
  CHECK_THROWS_WITH(parse_model(serialize_model(m), "nan.mtm"),
                    Catch::Contains("model file 'nan.mtm' is corrupt") && Catch::Contains("'activity.0.sigma_x'") &&
                        Catch::Contains("non-finite") && Catch::Contains("row 1, column 0"));
  m.estimator.put("activity.0.sigma_x", Eigen::MatrixXd::Identity(2, 2));
  m.estimator.put("bandwidth", std::numeric_limits<double>::infinity());
  CHECK_THROWS_WITH(parse_model(serialize_model(m), "inf.mtm"), Catch::Contains("'bandwidth'") && Catch::Contains("not finite"));
}

TEST_CASE("advise_huge_pages keeps what the buffers hold", "[model][memory]") {
  // The model reader and nadaraya_watson advise their fresh matrices before filling them; the
  // advice may collapse pages already written (here the first half of `a`) into a huge page,
  // i.e. copy them. Every value must read back, written before or after the advice.
  Eigen::MatrixXd a(1000, 700), b(300, 900), small(10, 10);  // 5.6 MB, 2.2 MB, below the minimum
  const auto value = [](Eigen::Index r, Eigen::Index c, double m) { return m * (static_cast<double>(r) * 1e-3 + c); };
  for (Eigen::Index c = 0; c < a.cols() / 2; ++c)
    for (Eigen::Index r = 0; r < a.rows(); ++r) a(r, c) = value(r, c, 1);
  small.setConstant(7);
  advise_huge_pages({fresh_buffer(a), fresh_buffer(b), fresh_buffer(small), FreshBuffer{}, FreshBuffer{a.data(), 8}});
  for (Eigen::Index c = a.cols() / 2; c < a.cols(); ++c)
    for (Eigen::Index r = 0; r < a.rows(); ++r) a(r, c) = value(r, c, 1);
  for (Eigen::Index c = 0; c < b.cols(); ++c)
    for (Eigen::Index r = 0; r < b.rows(); ++r) b(r, c) = value(r, c, -2);
  Eigen::Index wrong = 0;
  for (Eigen::Index c = 0; c < a.cols(); ++c)
    for (Eigen::Index r = 0; r < a.rows(); ++r) wrong += a(r, c) != value(r, c, 1);
  for (Eigen::Index c = 0; c < b.cols(); ++c)
    for (Eigen::Index r = 0; r < b.rows(); ++r) wrong += b(r, c) != value(r, c, -2);
  CHECK(wrong == 0);
  CHECK((small.array() == 7).all());
}
