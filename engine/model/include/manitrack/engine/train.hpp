// Training the compound model from a TrainingSet, the config's role sections and its [train]
// section (TrainOptions, engine/schema).
#pragma once

#include "manitrack/data/history.hpp"

#include <iosfwd>
#include <string>
#include <vector>

#include "manitrack/data/dataset.hpp"
#include "manitrack/engine/compound_model.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/estimator.hpp"
#include "manitrack/engine/schema.hpp"

namespace manitrack::engine {

// The sections training reads ([train] as TrainOptions; [model], [data], [tracker]) are declared
// in engine/schema (schema.hpp), included here for the code that trains.

// What training did, for the app's summary.
struct ManifoldReport {
  std::string name;
  Eigen::Index frames = 0;
  Eigen::Index latent_dim = 0;
  std::string embedding_report;                        // the embedder's own report, if any
  std::vector<std::pair<std::string, std::string>> bandwidths;  // "pose_regressor.bandwidth" -> "0.031 0.027"
  double seconds_embed = 0, seconds_pose = 0, seconds_sensor = 0, seconds_prior = 0, seconds_dynamics = 0,
         seconds_readout = 0;  // 0 = no pose_readout
};
struct TrainReport {
  std::vector<ManifoldReport> manifolds;
  std::vector<std::string> standing_used, standing_rejected;  // recordings behind y0
  double seconds_total = 0;
  double readout_bandwidth = 0, seconds_pooled_readout = 0;  // readout_bandwidth = pooled only
  double evidence_bandwidth = 0;  // [train] evidence_history only
  std::string brief() const;  // one line
  std::string full() const;   // one block per manifold
};

// Trains one manifold per activity (global = one manifold over all activities) with `options`
// (the config's [train], TrainOptions::from). The components come from the config's role
// sections ([role.activity] overrides per activity; the global manifold uses the role sections
// alone); no engine section is read here. Progress goes to ctx.log.
CompoundModel train_compound_model(const TrainingSet& set, const TrainContext& ctx, const TrainOptions& options,
                                   bool global, TrainReport* report = nullptr);

}  // namespace manitrack::engine
