// What manitrack-train, manitrack-track and manitrack-evaluate share: turning a fold or a
// manifest into a TrainingSet with its sensor set, training a method from a config, and
// packing the result into a ModelFile.
#pragma once

#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "manitrack/data/dataset.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/estimator.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/engine/registry.hpp"

namespace manitrack::engine {

// The sensor set recordings built with `options` carry (options.sensors, else the source's
// default six), with its column names.
SensorSetup sensor_setup(const data::Recording& example, const data::FoldOptions& options);

// A fold's training part with activity ids and sensor column names.
TrainingSet training_set(const data::Fold& fold, const data::FoldOptions& options);

// Trains `method` on `set` (the method table must hold it) and packs the model file:
// method, the resolved config text, activities, sensor set, body model (from the first
// recording), the estimator's state. `config_text` is stored verbatim.
struct TrainedMethod {
  std::unique_ptr<Estimator> estimator;
  ModelFile file;
};
TrainedMethod train_method(const std::string& method, const TrainingSet& set, const SensorSetup& sensors,
                           const TrainContext& ctx, const std::string& config_text);

}  // namespace manitrack::engine
