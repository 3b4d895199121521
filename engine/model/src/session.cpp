#include "manitrack/engine/session.hpp"

#include "manitrack/data/sensors.hpp"
#include "manitrack/engine/sensor_fit_estimator.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::engine {

SensorSetup sensor_setup(const data::Recording& example, const data::FoldOptions& options) {
  if (!example.body) throw Error("sensor_setup: recording '" + example.name + "' has no body model");
  SensorSetup setup;
  setup.observation = options.observation;
  setup.sensors = options.sensors.empty() ? data::skeleton_profile(example.source).sensors : options.sensors;
  setup.columns = data::SensorModel(*example.body, setup.sensors).columns(options.observation);
  if (static_cast<Eigen::Index>(setup.columns.size()) != example.sensors.cols()) {
    throw Error("sensor_setup: recording '" + example.name + "' has " + std::to_string(example.sensors.cols()) +
                " sensor columns, its sensor set names " + std::to_string(setup.columns.size()));
  }
  return setup;
}

TrainingSet training_set(const data::Fold& fold, const data::FoldOptions& options) {
  if (fold.train.empty()) throw Error("fold '" + fold.name + "' has no training recordings");
  return TrainingSet::from_fold(fold, sensor_setup(fold.train.front(), options).columns);
}

TrainedMethod train_method(const std::string& method, const TrainingSet& set, const SensorSetup& sensors,
                           const TrainContext& ctx, const std::string& config_text) {
  set.validate();
  const MethodEntry& entry = find_method(method);
  TrainedMethod out;
  out.estimator = entry.train(set, ctx);
  out.file.method = method;
  out.file.config_text = config_text;
  out.file.activities = set.activities;
  out.file.sensors = sensors;
  out.file.body = set.recordings.front().body;
  out.estimator->save(out.file.estimator);
  // After save: the wrapper trains nothing; the config text carries [sensor_fit] for the loader.
  out.estimator = with_sensor_fit(std::move(out.estimator), SensorFitOptions::from(ctx.config), out.file.body,
                                  sensors.sensors, sensors.observation);
  return out;
}

}  // namespace manitrack::engine
