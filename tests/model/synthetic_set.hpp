// A small synthetic training set with real structure, for training the compound model with the
// real plugins in a second: per activity a closed 1-D curve in a 6-D pose space (different
// curves per activity), sensors a smooth function of the pose. Each recording starts with a
// short still lead-in at the standing pose (all zeros) so y0 is known.
#pragma once

#include <cmath>
#include <random>
#include <string>

#include "manitrack/engine/estimator.hpp"

namespace synthetic_set {

inline Eigen::RowVectorXd pose(int activity, double phase, double amplitude) {
  Eigen::RowVectorXd y = Eigen::RowVectorXd::Zero(6);
  const double c = std::cos(phase), s = std::sin(phase);
  if (activity == 0) {
    y << amplitude * (1 - c), amplitude * s, 0.2 * amplitude * (1 - c), 0, 0, 0;
  } else {
    y << 0, 0, 0, amplitude * (1 - c), amplitude * s, 0.3 * amplitude * s;
  }
  return y;
}

inline Eigen::RowVectorXd sensors(const Eigen::RowVectorXd& y) {
  Eigen::RowVectorXd s(4);
  s << 40 * std::sin(y[0]) + 10 * y[2], 40 * y[1], 40 * std::sin(y[3]), 40 * y[4] + 10 * y[5];
  return s;
}

// `frames` per recording: `lead` still frames at y = 0, then the cycle (period 40 frames).
inline manitrack::data::Recording recording(int activity, int take, int frames, int lead, std::uint64_t seed) {
  manitrack::data::Recording r;
  r.activity = activity == 0 ? "left" : "right";
  r.name = r.activity + "_" + std::to_string(take);
  r.take = std::to_string(take);
  r.poses.resize(frames, 6);
  r.sensors.resize(frames, 4);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, 0.5);
  const double amplitude = 0.8 + 0.05 * take;
  for (int t = 0; t < frames; ++t) {
    const double phase = t < lead ? 0.0 : 2 * M_PI * (t - lead) / 40.0;
    r.poses.row(t) = pose(activity, phase, amplitude);
    // A standing person is never perfectly still (and identical rows would make leave-one-out
    // bandwidths collapse).
    for (int j = 0; j < 6; ++j) r.poses(t, j) += 0.002 * noise(rng);
    r.sensors.row(t) = sensors(r.poses.row(t));
    for (int j = 0; j < 4; ++j) r.sensors(t, j) += noise(rng);
  }
  return r;
}

inline manitrack::engine::TrainingSet training_set(int takes = 2, int frames = 160) {
  manitrack::engine::TrainingSet set;
  set.activities = {"left", "right"};
  set.sensor_columns = {"a.pitch", "a.roll", "b.pitch", "b.roll"};
  for (int a = 0; a < 2; ++a) {
    for (int k = 0; k < takes; ++k) {
      set.recordings.push_back(recording(a, k, frames, 10, 100 * a + k));
      set.activity_of.push_back(a);
    }
  }
  return set;
}

// A test stream: `frames` of activity 0 then `frames` of activity 1, each from the standing pose.
inline Eigen::MatrixXd test_stream(int frames, std::vector<int>* truth = nullptr) {
  manitrack::data::Recording a = recording(0, 7, frames, 5, 991), b = recording(1, 7, frames, 5, 992);
  Eigen::MatrixXd s(2 * frames, 4);
  s << a.sensors, b.sensors;
  if (truth) {
    truth->assign(frames, 0);
    truth->insert(truth->end(), frames, 1);
  }
  return s;
}

// The true poses of test_stream(frames).
inline Eigen::MatrixXd test_poses(int frames) {
  manitrack::data::Recording a = recording(0, 7, frames, 5, 991), b = recording(1, 7, frames, 5, 992);
  Eigen::MatrixXd y(2 * frames, 6);
  y << a.poses, b.poses;
  return y;
}

inline const char* config_text() {
  return "[model]\nmethod = compound\n"
         "[embedder]\nplugin = laplacian_eigenmaps\nk = 10\n"
         "[pose_regressor]\nplugin = nadaraya_watson\n"
         "[sensor_regressor]\nplugin = nadaraya_watson\n"
         "[prior]\nplugin = gaussian_kde\n"
         "[dynamics]\nplugin = random_walk\ncovariance = consecutive\n"
         "[tracker]\nparticles = 100\nsmoothness_weight = 0\nswitch_prior = peak_normalised\n"
         "sensor_covariance = residual\nsensor_std_floor = 1\n";
}

}  // namespace synthetic_set
