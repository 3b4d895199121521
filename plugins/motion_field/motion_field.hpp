// Learned latent dynamics, a motion field on the manifold (issue 10: "waving and raising the
// same arm differ mainly in how they move, not where"):
//
//   x_t = x_{t-1} + gain · v(x_{t-1}) + e,   e ~ N(0, noise_scale · Σ_e)
//
// v is the Nadaraya-Watson regression of the training steps d_i = x_{i+1} - x_i (consecutive
// frames of one recording) on x_i, with a Gaussian kernel of bandwidth h_j = bandwidth_scale ·
// Scott's rule (σ_j n^{-1/(d+4)}) per latent dimension, summed over the training points within
// 3h (the nearest point's step where none is). Σ_e is the diagonal covariance of what the field
// does not explain, d_i - v(x_i) (uncentred, as random_walk's consecutive covariance), so with
// gain = 0 the model is a random walk with that smaller residual step. GPDM (Wang, Fleet &
// Hertzmann 2008) learns such a mapping jointly with the embedding; here the embedding is fixed
// and only the first-order field is learned, which is what a particle filter can use per frame.
//
// Parameters (name, default): bandwidth_scale = 1 (> 0), gain = 1 (>= 0), noise_scale = 1 (> 0).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/sdk/options.hpp"
#include "manitrack/sdk/plugin.hpp"

namespace manitrack::plugins {

class MotionField final : public Dynamics {
 public:
  static constexpr const char* kName = "motion_field";
  static constexpr int kStateVersion = 1;

  // Hyper-parameters, each declared once in options(); the initialisers are the defaults.
  struct Options {
    double bandwidth_scale = 1.0;  // multiplies Scott's-rule bandwidth of the velocity regression
    double gain = 1.0;             // multiplies the learned velocity (0 = random walk with the residual step)
    double noise_scale = 1.0;      // multiplies the residual step covariance
  };
  static const OptionTable<Options>& options();
  static std::vector<ParameterSpec> parameters() { return options().specs(); }
  explicit MotionField(const ParameterValues& values);
  explicit MotionField(Options options);
  ~MotionField() override;

  void fit(const MatrixRef& X, const std::vector<Eigen::Index>& sequence_starts) override;
  // Moves every row by gain · v(row) and adds N(0, noise_scale Σ_e) noise, rows in order (one
  // Gaussian draw per column), so a run is reproducible for a seed.
  void propagate(Rng& rng, Eigen::Ref<Eigen::MatrixXd> particles) const override;
  Eigen::Index dim() const override;

  void save(StateArchive& archive) const override;
  void load(const StateArchive& archive) override;

  // v at each row of `points` (m x d); throws before fit/load.
  Eigen::MatrixXd velocity(const MatrixRef& points) const;
  const Eigen::VectorXd& bandwidth() const { return h_; }
  const Eigen::VectorXd& noise_variance() const { return noise_var_; }

 private:
  struct Index;
  void require_fitted(const char* what) const;
  void build_index();
  void velocity_at(const double* x, double* v) const;

  Options options_;
  bool fitted_ = false;
  Eigen::MatrixXd origins_;  // x_i (saved as given, so load() rebuilds points_ bit for bit)
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> points_;  // x_i / h
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> steps_;   // d_i
  Eigen::VectorXd h_, noise_var_, noise_sd_;
  std::unique_ptr<Index> index_;
};

}  // namespace manitrack::plugins
