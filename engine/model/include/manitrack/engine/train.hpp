// Training the compound model from a TrainingSet and a config, and the engine sections
// [model], [train] and [data] (the [tracker] section is declared in particle_filter.hpp).
#pragma once

#include "manitrack/data/history.hpp"

#include <iosfwd>
#include <string>
#include <vector>

#include "manitrack/data/dataset.hpp"
#include "manitrack/engine/compound_model.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/estimator.hpp"

namespace manitrack::engine {

// [model]
//   method = compound    which method the config trains: compound | global_manifold |
//                        nearest_neighbour | direct_regression (any name in the method table)
SectionSpec model_section();
std::string model_method(const Config& config);

// [train]
struct TrainOptions {
  // Activities whose clips start standing, used for y0 (comma separated). Empty = automatic:
  // every clip whose first `standing_lead_frames` move at most twice the median speed.
  std::vector<std::string> standing_activities;
  int standing_lead_frames = 10;  // frames at the start of a clip averaged into y0
  // Keep every k-th training frame (all components see the thinned set). 1 = all frames (paper).
  // Raise to trade accuracy for training speed; the embedder's own `subsample` is usually better.
  int frame_step = 1;
  // Inputs of the optional pose_readout: true = [x s] (latent and observation), false = s only
  // (a per-activity sensor -> pose regression; the tracker then supplies only the activity).
  bool readout_latent = true;
  // readout_bandwidth = pooled: one bandwidth for every readout plus the grouped pooled readout
  // (CompoundModel::pooled_readout).
  bool readout_pooled = false;
  // readout_bandwidth = pooled: the readouts and the pooled readout keep every k-th of their
  // training frames (speed; the bandwidth is still tuned on all of them). 1 = all.
  int readout_frame_step = 1;
  // readout_bandwidth = pooled: the input of the pooled readout is the observation history
  // [s_{t+o} for o in readout_history] (data/history.hpp) instead of s_t alone ("0"). Causal
  // offsets only: the tracker builds the same feature online from the frames it has seen.
  data::ObservationHistory readout_history;
  static TrainOptions from(const ParameterValues& values);
};
SectionSpec train_section();

// [data]: how training/test data are built from a named split (manitrack-train --split,
// manitrack-evaluate): observation kind, noise, frame rate, frame step, test order seed.
SectionSpec data_section();
data::FoldOptions fold_options(const ParameterValues& data_values);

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
  std::string brief() const;  // one line
  std::string full() const;   // one block per manifold
};

// Trains one manifold per activity (global = one manifold over all activities). The
// components come from the config's role sections ([role.activity] overrides per activity;
// the global manifold uses the role sections alone). Progress goes to ctx.log.
CompoundModel train_compound_model(const TrainingSet& set, const TrainContext& ctx, bool global,
                                   TrainReport* report = nullptr);

}  // namespace manitrack::engine
