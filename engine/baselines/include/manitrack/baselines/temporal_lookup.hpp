// temporal_lookup: frame lookups that look at a few frames of history (issue 10 point 1), the
// baselines the compound tracker has to beat over time. Trained and scored on exactly the frames
// the other methods see (engine::Estimator in the method table, register_baseline_methods()).
//
//   pose      distance-weighted mean pose of the k training frames nearest to the history
//             feature z_t = [s_{t+o} for o in offsets] (data/history.hpp; k = 1: nearest
//             neighbour; weight 1/distance as scikit-learn's weights='distance', an exact match
//             alone when a distance is 0). Training features are built per training recording.
//   activity  nearest: the label of the nearest training feature;
//             vote:    the majority of those labels over the last vote_window frames (causal) or a
//                      window of vote_window frames centred on t (vote_centred = true, offline);
//             hmm:     engine::ActivityHmm (stay probability hmm_stay) over activities with
//                      evidence p_a(z_t) = (1/N_a) Σ_i exp(-|z_t - z_i|² / 2h²), a Gaussian kernel
//                      density of activity a's training features (h = hmm_bandwidth) summed over
//                      its hmm_neighbours nearest frames; forward pass (causal) or forward-backward
//                      (hmm_pass = forward_backward, offline).
//   self_calibration = neighbours: the test stream's mounting offsets estimated online as the
//             compound tracker does (data/self_calibration.hpp): after each frame, each column's
//             residual to the neighbours' training reading (the offset-0 block of their features,
//             weighted as the pose) enters a forgetting mean that is removed from the next frame
//             before its feature is built. Offline variants calibrate in the same forward order;
//             future frames in a feature carry the current offsets.
// Offline variants (a positive offset, vote_centred, forward_backward) are not causal(): they run
// on whole recorded sequences through estimate_sequence(). Missing sensor values (NaN) are left
// out of every distance (SensorIndex). Config section [temporal_lookup] (keys below, all optional).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "manitrack/baselines/sensor_index.hpp"
#include "manitrack/data/history.hpp"
#include "manitrack/data/self_calibration.hpp"
#include "manitrack/engine/activity_hmm.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/estimator.hpp"

namespace manitrack::baselines {

struct TemporalLookupOptions {
  data::ObservationHistory history;   // offsets = "0"
  int k = 10;                         // neighbours averaged for the pose
  enum class Activity { Nearest, Vote, Hmm } activity = Activity::Nearest;
  int vote_window = 15;
  bool vote_centred = false;
  double hmm_stay = 0.999;
  int hmm_neighbours = 30;
  double hmm_bandwidth = 5.0;         // observation units (degrees for pitch/roll)
  bool hmm_smooth = false;            // hmm_pass = forward_backward
  bool self_calibration = false;      // self_calibration = neighbours (needs offset 0)
  data::SelfCalibrationOptions calibration;

  static engine::SectionSpec section();
  // From [temporal_lookup] (absent keys take the defaults above); errors name file:line.
  static TemporalLookupOptions from(const engine::Config& config);
  bool causal() const;
  std::string describe() const;  // one line for logs and the model file
};

class TemporalLookup final : public engine::Estimator {
 public:
  static constexpr const char* kName = "temporal_lookup";
  static constexpr int kStateVersion = 1;

  static std::unique_ptr<TemporalLookup> train(const engine::TrainingSet& set, TemporalLookupOptions options,
                                               std::ostream* log = nullptr);
  static std::unique_ptr<TemporalLookup> load(const StateArchive& archive);

  std::string method() const override { return kName; }
  const std::vector<std::string>& activities() const override { return activities_; }
  Eigen::Index sensor_dim() const override { return sensor_dim_; }
  Eigen::Index pose_dim() const override { return poses_.cols(); }
  bool causal() const override { return options_.causal(); }
  void reset(std::uint64_t seed) override;
  // Causal variants only (throws otherwise: use estimate_sequence on a recorded sequence).
  void step(const Eigen::Ref<const Eigen::VectorXd>& s, engine::FrameEstimate& out) override;
  void estimate_sequence(const Eigen::Ref<const Eigen::MatrixXd>& sensors, std::uint64_t seed,
                         std::vector<engine::FrameEstimate>& out) override;
  void save(StateArchive& archive) const override;

  const TemporalLookupOptions& options() const { return options_; }
  // self_calibration = neighbours: the offsets removed from the next frame (zeros otherwise).
  Eigen::VectorXd sensor_offsets() const { return calibration_.offsets(); }

 private:
  TemporalLookup() = default;
  void build_indices();
  // Pose and nearest label of one feature (pose NaN, label -1 when every value is missing); with
  // `reference`, also the neighbours' training reading of the current frame (sensor_dim values,
  // weighted as the pose; NaN when nothing was found).
  void lookup(const double* z, engine::FrameEstimate& out, double* reference = nullptr) const;
  // log p_a(z) for every activity (-inf where no information).
  void log_evidence(const double* z, Eigen::Ref<Eigen::VectorXd> out) const;
  // The activity decision of the causal variants for the newest frame.
  void decide_causal(const double* z, engine::FrameEstimate& out);

  TemporalLookupOptions options_;
  std::vector<std::string> activities_;
  std::vector<std::string> sensor_columns_;
  Eigen::Index sensor_dim_ = 0;
  std::unique_ptr<SensorIndex> index_;               // every training feature
  std::vector<std::unique_ptr<SensorIndex>> per_activity_;  // hmm evidence
  std::vector<double> log_count_;                    // log N_a
  Eigen::MatrixXd poses_;
  Eigen::VectorXi activity_;
  // Causal state.
  data::HistoryBuffer buffer_;
  Eigen::VectorXd feature_, evidence_;
  Eigen::Index current_block_ = -1;  // position of offset 0 in the feature (-1: none)
  data::SelfCalibration calibration_;
  Eigen::VectorXd calibrated_, reference_;
  engine::ActivityHmm hmm_;
  std::vector<int> recent_labels_;  // ring of the last vote_window labels
  long long frames_ = 0;
  mutable std::vector<Eigen::Index> rows_;
  mutable std::vector<double> dist_;
};

}  // namespace manitrack::baselines
