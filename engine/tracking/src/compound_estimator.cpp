#include "manitrack/engine/compound_estimator.hpp"

#include <algorithm>
#include <sstream>

#include "manitrack/engine/activity_hmm.hpp"

#include <nanoflann.hpp>

#include "manitrack/engine/train.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::engine {

struct CompoundEstimator::LatentIndex {
  using Tree = nanoflann::KDTreeEigenMatrixAdaptor<Eigen::MatrixXd, -1, nanoflann::metric_L2_Simple>;
  explicit LatentIndex(const Eigen::MatrixXd& points)
      : points(points), tree(points.cols(), std::cref(this->points), 16) {
    tree.index->buildIndex();
  }
  Eigen::MatrixXd points;
  Tree tree;
  std::vector<Eigen::Index> idx = std::vector<Eigen::Index>(kGlobalVoteNeighbours);
  std::vector<double> dist = std::vector<double>(kGlobalVoteNeighbours);
};

CompoundEstimator::CompoundEstimator(std::shared_ptr<const CompoundModel> model, TrackerOptions options)
    : model_(std::move(model)) {
  filter_ = std::make_unique<ParticleFilter>(model_, std::move(options));
  if (model_->global_manifold) {
    const ActivityModel& m = model_->manifolds.front();
    if (m.latent_train.rows() != m.activity_train.size() || m.latent_train.rows() == 0) {
      throw Error("global_manifold: the model lacks its training embedding and labels");
    }
    index_ = std::make_unique<LatentIndex>(m.latent_train);
    votes_.assign(model_->activities.size(), 0);
  }
}

CompoundEstimator::~CompoundEstimator() = default;

std::string CompoundEstimator::method() const { return model_->global_manifold ? "global_manifold" : "compound"; }

void CompoundEstimator::reset(std::uint64_t seed) { filter_->reset(seed); }

void CompoundEstimator::set_options(const TrackerOptions& options) {
  filter_ = std::make_unique<ParticleFilter>(model_, options);
}

Estimator::RuntimeOptions CompoundEstimator::runtime_options() const {
  return {"tracker", TrackerOptions::parameters(), options().to_values().values()};
}

void CompoundEstimator::set_runtime_options(const ParameterValues& values) {
  set_options(TrackerOptions::from(values));
}

bool CompoundEstimator::causal() const { return filter_->options().mode != TrackerOptions::Mode::Offline; }

void CompoundEstimator::step(const Eigen::Ref<const Eigen::VectorXd>& s, FrameEstimate& out) {
  if (!causal())
    throw Error("[tracker] mode = offline smooths over a whole recorded sequence and cannot run frame by frame; "
                "use mode = online for a stream");
  step_online(s, out);
}

void CompoundEstimator::step_online(const Eigen::Ref<const Eigen::VectorXd>& s, FrameEstimate& out) {
  filter_->step(s, out);
  if (index_) vote_global(out);
}

void CompoundEstimator::estimate_sequence(const Eigen::Ref<const Eigen::MatrixXd>& sensors, std::uint64_t seed,
                                          std::vector<FrameEstimate>& out) {
  if (causal()) {
    Estimator::estimate_sequence(sensors, seed, out);
    return;
  }
  const Eigen::Index n = sensors.rows(), dy = model_->pose_dim;
  out.resize(static_cast<std::size_t>(n));
  filter_->reset(seed);
  // A readout history with future frames reads them from the sequence itself.
  struct Lookahead {
    ParticleFilter& filter;
    ~Lookahead() { filter.clear_lookahead(); }
  } lookahead{*filter_};
  if (filter_->needs_lookahead()) filter_->set_lookahead(sensors);
  const bool hmm = filter_->uses_hmm();
  const int M = static_cast<int>(model_->manifolds.size());
  std::vector<ParticleFilter::HmmFrame> frames(hmm ? static_cast<std::size_t>(n) : 0);
  Eigen::MatrixXd evidence(hmm ? n : 0, M), raw(n, dy);
  Eigen::VectorXd s(sensors.cols());
  // 1. The causal filter over the whole sequence, keeping what the smoother needs.
  for (Eigen::Index t = 0; t < n; ++t) {
    s = sensors.row(t).transpose();
    step_online(s, out[static_cast<std::size_t>(t)]);
    raw.row(t) = filter_->raw_pose().transpose();
    if (hmm) {
      frames[static_cast<std::size_t>(t)] = filter_->hmm_frame();
      evidence.row(t) = filter_->hmm_frame().evidence.transpose();
    }
  }
  // 2. Activity: p(a_t | every frame) by forward-backward; the pose read out with it.
  if (hmm) {
    const Eigen::MatrixXd posterior = ActivityHmm(M, filter_->options().hmm_stay).smooth(evidence);
    Eigen::VectorXd pose(dy);
    for (Eigen::Index t = 0; t < n; ++t) {
      FrameEstimate& e = out[static_cast<std::size_t>(t)];
      const ParticleFilter::HmmFrame& f = frames[static_cast<std::size_t>(t)];
      Eigen::Index best = 0;
      const double p = posterior.row(t).maxCoeff(&best);
      if (!index_) {
        e.activity = static_cast<int>(best);
        e.confidence = p;
      }
      const Eigen::Index d = model_->manifolds[static_cast<std::size_t>(best)].latent_dim;
      e.latent = f.latents.row(best).head(d).transpose();
      if (f.complete) {
        filter_->combine_groups(posterior.row(t).transpose(), f, pose);
        raw.row(t) = pose.transpose();
      } else if (filter_->options().pose_estimate == TrackerOptions::PoseEstimate::Latent) {
        // activity_model = bank with the method's pose: f_{x→y} of the smoothed activity's latent.
        Eigen::Map<Eigen::MatrixXd> yq(pose.data(), 1, dy);
        model_->manifolds[static_cast<std::size_t>(best)].pose_regressor->predict(e.latent.transpose(), yq);
        raw.row(t) = pose.transpose();
      }
    }
  }
  // 3. Pose smoothing both ways (a zero-phase exponential smoother), restarting where the filter
  //    re-initialised, as the causal one does.
  const double b = filter_->options().pose_smoothing;
  if (b > 0) {
    for (Eigen::Index t = 1; t < n; ++t)
      if (!out[static_cast<std::size_t>(t)].reinitialised) raw.row(t) = b * raw.row(t - 1) + (1 - b) * raw.row(t);
    for (Eigen::Index t = n - 2; t >= 0; --t)
      if (!out[static_cast<std::size_t>(t + 1)].reinitialised) raw.row(t) = b * raw.row(t + 1) + (1 - b) * raw.row(t);
  }
  for (Eigen::Index t = 0; t < n; ++t) out[static_cast<std::size_t>(t)].pose = raw.row(t).transpose();
}

void CompoundEstimator::vote_global(FrameEstimate& out) {
  const Eigen::Index k = std::min<Eigen::Index>(kGlobalVoteNeighbours, index_->points.rows());
  const std::size_t found = index_->tree.index->knnSearch(out.latent.data(), k, index_->idx.data(), index_->dist.data());
  std::fill(votes_.begin(), votes_.end(), 0);
  const Eigen::VectorXi& labels = model_->manifolds.front().activity_train;
  for (std::size_t i = 0; i < found; ++i) ++votes_[labels[index_->idx[i]]];
  // Ties go to the label of the nearest frame among the tied ones (results come sorted by distance).
  int best = labels[index_->idx[0]];
  for (std::size_t i = 0; i < found; ++i) {
    const int a = labels[index_->idx[i]];
    if (votes_[a] > votes_[best]) best = a;
  }
  out.activity = best;
  out.confidence = found ? static_cast<double>(votes_[best]) / static_cast<double>(found) : 0.0;
}

void CompoundEstimator::save(StateArchive& archive) const {
  archive.plugin = method();
  archive.state_version = 1;
  StateArchive model;
  model_->save(model);
  put_nested(archive, "model", model);
  const ParameterValues tracker = filter_->options().to_values();  // named: values() refers into it
  for (const auto& [k, v] : tracker.values()) archive.put("tracker." + k, v);
}

std::unique_ptr<CompoundEstimator> CompoundEstimator::load(StateArchive archive,
                                                           const PluginRegistry& registry,
                                                           const CompoundModel::ParameterOverrides& overrides) {
  if (archive.plugin != "compound" && archive.plugin != "global_manifold") {
    throw Error("state of method '" + archive.plugin + "' cannot be loaded as the compound tracker");
  }
  archive.require_version(archive.plugin, 1);
  auto model = std::make_shared<CompoundModel>(CompoundModel::load(take_nested(archive, "model"), registry, overrides));
  std::map<std::string, std::string> given;
  for (const auto& spec : TrackerOptions::parameters()) {
    if (archive.has("tracker." + spec.name)) given[spec.name] = archive.get_string("tracker." + spec.name);
  }
  TrackerOptions options =
      TrackerOptions::from(resolve_parameters(TrackerOptions::parameters(), given, "[tracker] stored in the model file"));
  return std::make_unique<CompoundEstimator>(std::move(model), options);
}

void register_compound_methods() {
  auto train = [](bool global) {
    return [global](const TrainingSet& set, const TrainContext& ctx) -> std::unique_ptr<Estimator> {
      // The config's engine sections, read once (engine/schema); training itself reads none.
      const EngineOptions options = EngineOptions::from(ctx.config);
      TrainReport report;
      auto model = std::make_shared<CompoundModel>(train_compound_model(set, ctx, options.train, global, &report));
      if (ctx.log) *ctx.log << report.full();
      return std::make_unique<CompoundEstimator>(std::move(model), options.tracker);
    };
  };
  auto load = [](const StateArchive& ar, const PluginRegistry& registry) -> std::unique_ptr<Estimator> {
    return CompoundEstimator::load(ar, registry);
  };
  auto load_owned = [](StateArchive&& ar, const PluginRegistry& registry) -> std::unique_ptr<Estimator> {
    return CompoundEstimator::load(std::move(ar), registry);
  };
  register_method({"compound", "one manifold per activity + switching particle filter (Schwarz et al.)",
                   train(false), load, {}, load_owned});
  register_method({"global_manifold", "one manifold for all activities + particle filter (the paper's motivation)",
                   train(true), load, {}, load_owned});
}

}  // namespace manitrack::engine
