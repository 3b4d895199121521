// Random-walk pose dynamics: x_t ~ N(x_{t-1}, Sigma_x), Sigma_x diagonal (the paper's
// equation (3) within an activity).
//
// Where Sigma_x comes from (parameter `covariance`):
//   latent      the paper: the diagonal covariance of the whole training embedding X
//               (per-column variance, N - 1 denominator). docs/method.md ("Dynamics within an activity"): this
//               step is far too large (particles jump across the manifold every frame);
//               kept for reproducing the paper.
//   consecutive the mean squared per-frame step: Sigma_jj = mean over all pairs (i, i+1)
//               inside one recording of (X[i+1, j] - X[i, j])^2. Uncentred on purpose: a
//               random walk has zero-mean steps, so its variance is the step's second
//               moment (any drift of the training motion is part of the spread).
// Either is then multiplied by `scale` (a factor on the covariance, i.e. scale = 0.01
// means steps of 10% of the standard deviation).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/sdk/options.hpp"
#include "manitrack/sdk/plugin.hpp"

namespace manitrack::plugins {

class RandomWalk final : public Dynamics {
 public:
  static constexpr const char* kName = "random_walk";
  static constexpr int kStateVersion = 1;

  enum class Covariance { Latent, Consecutive };
  // Hyper-parameters, each declared once in options(); the initialisers are the defaults.
  struct Options {
    Covariance covariance = Covariance::Consecutive;  // see above; latent is the paper
    double scale = 1.0;                               // multiplies the covariance
  };
  static const OptionTable<Options>& options();
  static std::vector<ParameterSpec> parameters() { return options().specs(); }
  explicit RandomWalk(const ParameterValues& values);
  explicit RandomWalk(Options options);

  void fit(const MatrixRef& X, const std::vector<Eigen::Index>& sequence_starts) override;
  // Adds independent N(0, Sigma_x) noise to every row, drawn row by row from `rng`
  // (row 0 first, columns in order), so a run is reproducible for a seed.
  void propagate(Rng& rng, Eigen::Ref<Eigen::MatrixXd> particles) const override;
  Eigen::Index dim() const override;

  void save(StateArchive& archive) const override;
  void load(const StateArchive& archive) override;

  // Diagonal of Sigma_x (after `scale`); throws before fit/load.
  const Eigen::VectorXd& step_variance() const;

 private:
  void require_fitted(const char* what) const;

  Options options_;

  bool fitted_ = false;
  Eigen::VectorXd variance_;  // diagonal of Sigma_x, scale applied
  Eigen::VectorXd stddev_;    // its square root, used by propagate
};

}  // namespace manitrack::plugins
