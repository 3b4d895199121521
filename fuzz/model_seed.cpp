// Writes the model target's seed: the two-activity synthetic model of tests/model (a few tens
// of kB), with the compound method, the global manifold, and the self-calibrating temporal lookup
// (a baseline whose state holds its options); and a nearest-neighbour model of a small body with
// two sensors whose config has [sensor_fit], so that loading reaches the body's forward kinematics
// (engine SensorFitEstimator). Usage: fuzz_model_seed DIR
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "manitrack/baselines/baselines.hpp"
#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/data/kinematics.hpp"
#include "manitrack/data/rotation.hpp"
#include "manitrack/data/sensors.hpp"
#include "manitrack/engine/session.hpp"
#include "manitrack/sdk/error.hpp"
#include "synthetic_set.hpp"

using namespace manitrack;
using namespace manitrack::engine;

namespace {

// pelvis -> (left hip, right hip, upper -> lower -> hand): an arm that swings and bends. The hips
// carry Bandai's names: a model file does not store hip names, and [sensor_fit] finds them by these.
std::shared_ptr<const data::Skeleton> arm_skeleton() {
  auto s = std::make_shared<data::Skeleton>();
  s->names = {"pelvis", "UpperLeg_L", "UpperLeg_R", "upper", "lower", "hand"};  // hips the sensor model knows
  s->parents = {-1, 0, 0, 0, 3, 4};
  s->offsets.resize(6, 3);
  s->offsets << 0, 0, 0, 100, 0, 0, -100, 0, 0, 0, 0, 0, 0, -300, 0, 0, -250, 0;
  s->end_sites.setZero(6, 3);
  return s;
}

data::Motion arm_motion(const std::shared_ptr<const data::Skeleton>& s, double swing, int frames) {
  data::Motion m;
  m.skeleton = s;
  m.rotations.resize(frames, 4 * s->size());
  m.translations.resize(frames, 3 * s->size());
  for (int f = 0; f < frames; ++f) {
    const double t = 2 * M_PI * f / 40.0;
    for (int j = 0; j < s->size(); ++j) {
      data::set_quat(m.rotations, f, j, Eigen::Quaterniond::Identity());
      m.translations.block<1, 3>(f, 3 * j) = s->offsets.row(j);
    }
    data::set_quat(m.rotations, f, 3,
                   Eigen::Quaterniond(Eigen::AngleAxisd(swing * std::sin(t), Eigen::Vector3d::UnitX()) *
                                      Eigen::AngleAxisd(0.3 * std::cos(t), Eigen::Vector3d::UnitZ())));
    data::set_quat(m.rotations, f, 4, Eigen::Quaterniond(Eigen::AngleAxisd(0.4 + 0.3 * std::sin(t), Eigen::Vector3d::UnitX())));
  }
  return m;
}

void write_fitted_model(const std::string& path, const PluginRegistry& registry) {
  const auto skeleton = arm_skeleton();
  const std::vector<data::Motion> motions = {arm_motion(skeleton, 0.8, 60), arm_motion(skeleton, -0.5, 60)};
  const auto body = std::make_shared<const data::BodyModel>(
      data::BodyModel::fit(skeleton, {"pelvis", "upper", "lower", "hand"}, {&motions[0], &motions[1]}));
  SensorSetup sensors;
  sensors.sensors = {{"upper_s", "upper", "lower", "left"}, {"lower_s", "lower", "hand", "left"}};
  const data::SensorModel sm(*body, sensors.sensors);
  sensors.columns = sm.columns(data::Observation::PitchRoll);
  TrainingSet set;
  set.activities = {"forward", "back"};
  set.sensor_columns = sensors.columns;
  data::NoiseOptions noise;
  noise.enabled = true;
  for (std::size_t k = 0; k < motions.size(); ++k) {
    data::Recording r;
    r.name = set.activities[k] + "_1";
    r.activity = set.activities[k];
    r.poses = body->encode(motions[k]);
    r.joint_positions = body->joint_positions(motions[k]);
    r.sensors = sm.observe(data::forward_kinematics(motions[k]), 30, data::Observation::PitchRoll, noise, r.name);
    r.body = body;
    set.recordings.push_back(std::move(r));
    set.activity_of.push_back(static_cast<int>(k));
  }
  const std::string text = "[model]\nmethod = nearest_neighbour\n[sensor_fit]\nfraction = 1\ngain = adaptive\n";
  const Config config = Config::from_string(text, "fitted.ini");
  const TrainContext ctx{config, registry, nullptr, false};
  TrainedMethod t = train_method("nearest_neighbour", set, sensors, ctx, text);
  write_model_file(path, t.file);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_model_seed DIR\n");
    return 2;
  }
  try {
    register_compound_methods();
    baselines::register_baseline_methods();
    PluginRegistry::Options o;
    o.use_environment = false;
    o.use_install_prefix = false;
    const PluginRegistry registry(o);
    // Exact kernel sums instead of tabulated grids: the grids are rebuilt on every load, which
    // under ASan takes most of a second and would leave the fuzzer a few inputs per second.
    std::string text = synthetic_set::config_text();
    for (const char* role : {"[pose_regressor]\nplugin = nadaraya_watson\n", "[sensor_regressor]\nplugin = nadaraya_watson\n",
                             "[prior]\nplugin = gaussian_kde\n"}) {
      const std::size_t at = text.find(role);
      if (at == std::string::npos) throw Error(std::string("synthetic config has no ") + role);
      text.insert(at + std::string(role).size(), "evaluation = exact\n");
    }
    const Config config = Config::from_string(text, "synthetic.ini");
    const TrainContext ctx{config, registry, nullptr, false};
    const TrainingSet set = synthetic_set::training_set();
    SensorSetup sensors;
    sensors.sensors = {{"a", "SegA", "EndA", "left"}, {"b", "SegB", "EndB", "right"}};
    sensors.columns = set.sensor_columns;
    for (const char* method : {"compound", "global_manifold"}) {
      TrainedMethod t = train_method(method, set, sensors, ctx, text);
      write_model_file(std::string(argv[1]) + "/" + method + ".mtm", t.file);
    }
    // A compound model with the pooled readout, an evidence density and the readout product
    // (its features, bandwidth and rows per activity are parsed and checked on load).
    const std::string product_text =
        text +
        "[pose_readout]\nplugin = nadaraya_watson\nbandwidth_mode = scalar\nevaluation = exact\n"
        "[train]\nreadout_inputs = sensors\nreadout_bandwidth = pooled\nsensor_readout = true\n"
        "evidence_history = 0,d4\nreadout_product = true\n";
    const Config product_config = Config::from_string(product_text, "product.ini");
    const TrainContext product_ctx{product_config, registry, nullptr, false};
    TrainedMethod product = train_method("compound", set, sensors, product_ctx, product_text);
    write_model_file(std::string(argv[1]) + "/readout_product.mtm", product.file);
    const std::string lookup_text =
        text + "\n[temporal_lookup]\noffsets = 0,-2\nactivity = hmm\nhmm_neighbours = 5\nself_calibration = neighbours\n";
    const Config lookup_config = Config::from_string(lookup_text, "synthetic.ini");
    const TrainContext lookup_ctx{lookup_config, registry, nullptr, false};
    TrainedMethod t = train_method("temporal_lookup", set, sensors, lookup_ctx, lookup_text);
    write_model_file(std::string(argv[1]) + "/temporal_lookup.mtm", t.file);
    write_fitted_model(std::string(argv[1]) + "/sensor_fit.mtm", registry);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_model_seed: %s\n", e.what());
    return 1;
  }
  return 0;
}
