// The compound tracker as an Estimator (methods "compound" and "global_manifold"), and the
// registration of both in the method table.
//
//  compound         one manifold per activity, the switching particle filter of
//                   particle_filter.hpp; the activity is the filter's.
//  global_manifold  the paper's motivation: ONE manifold learnt from every activity's poses,
//                   the same filter without switching. Its activity is decided by the latent
//                   estimate: the majority label among the `kGlobalVoteNeighbours` training frames
//                   nearest to x̂ in latent space (k-d tree), confidence = that label's share.
//                   Chosen over a separate per-frame sensor classifier so that the method stays
//                   "one manifold, nothing else": its classification shows how well a single
//                   manifold keeps activities apart.
#pragma once

#include <memory>
#include <vector>

#include "manitrack/engine/compound_model.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/estimator.hpp"
#include "manitrack/engine/particle_filter.hpp"
#include "manitrack/engine/schema.hpp"

namespace manitrack::engine {

constexpr int kGlobalVoteNeighbours = 10;

// The engine sections ([tracker] among them), engine_sections(), config_sections() and the
// up-front validate_configs() are engine/schema's (schema.hpp).

class CompoundEstimator final : public Estimator {
 public:
  CompoundEstimator(std::shared_ptr<const CompoundModel> model, TrackerOptions options);
  ~CompoundEstimator() override;

  std::string method() const override;
  const std::vector<std::string>& activities() const override { return model_->activities; }
  Eigen::Index sensor_dim() const override { return model_->sensor_dim; }
  Eigen::Index pose_dim() const override { return model_->pose_dim; }
  Eigen::Index latent_dim() const override { return model_->max_latent_dim(); }
  void reset(std::uint64_t seed) override;
  // [tracker] mode = offline is not causal: step() throws, estimate_sequence() runs the filter
  // over the sequence, then smooths the activity HMM forward-backward (activity_model = hmm) and
  // the pose both ways (pose_smoothing), so no estimate lags the motion.
  bool causal() const override;
  void step(const Eigen::Ref<const Eigen::VectorXd>& s, FrameEstimate& out) override;
  void estimate_sequence(const Eigen::Ref<const Eigen::MatrixXd>& sensors, std::uint64_t seed,
                         std::vector<FrameEstimate>& out) override;
  void save(StateArchive& archive) const override;

  // [tracker], through the Estimator interface (manitrack-track --set tracker.key=value).
  RuntimeOptions runtime_options() const override;
  void set_runtime_options(const ParameterValues& values) override;

  // Replaces the tracker options (e.g. ablations) without retraining; the next reset() starts
  // with them.
  void set_options(const TrackerOptions& options);
  const TrackerOptions& options() const { return filter_->options(); }
  const CompoundModel& model() const { return *model_; }
  const ParticleFilter& filter() const { return *filter_; }

  // By value: an rvalue archive (take_estimator) is restored without copying its matrices.
  static std::unique_ptr<CompoundEstimator> load(StateArchive archive, const PluginRegistry& registry,
                                                 const CompoundModel::ParameterOverrides& overrides = {});

 private:
  struct LatentIndex;
  void step_online(const Eigen::Ref<const Eigen::VectorXd>& s, FrameEstimate& out);
  void vote_global(FrameEstimate& out);
  std::shared_ptr<const CompoundModel> model_;
  std::unique_ptr<ParticleFilter> filter_;
  std::unique_ptr<LatentIndex> index_;  // global manifold only
  std::vector<int> votes_;
};

// Adds "compound" and "global_manifold" to the method table (idempotent).
void register_compound_methods();

}  // namespace manitrack::engine
