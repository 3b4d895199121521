// Principal component analysis as a linear Embedder: the cheap baseline for composing
// variants, with an out-of-sample transform (unlike Laplacian Eigenmaps).
//
// fit_transform(Y): mean mu, sample covariance C = (Y - mu)^T (Y - mu) / (N - 1), its
// d_x leading eigenvectors V (Eigen::SelfAdjointEigenSolver on the D x D covariance:
// D is a few dozen pose dimensions, so this is cheaper than an SVD of the N x D data).
// transform(Y) = (Y - mu) V, divided column-wise by sqrt(eigenvalue) when whitening.
// Sign: each principal axis (column of V) has its entry of largest magnitude positive,
// so the result does not depend on the eigensolver's arbitrary sign.
#pragma once

#include <string>
#include <vector>

#include <cstdint>

#include <Eigen/Core>

#include "manitrack/sdk/options.hpp"
#include "manitrack/sdk/plugin.hpp"

namespace manitrack::plugins {

class Pca final : public Embedder {
 public:
  static constexpr const char* kName = "pca";
  static constexpr int kStateVersion = 1;

  // Hyper-parameters, each declared once in options(); the initialisers are the defaults.
  struct Options {
    std::int64_t d_x = 2;  // principal components kept (latent dimension)
    // Divide each component by its standard deviation, so every latent column has unit variance
    // over the training rows (like Laplacian Eigenmaps' unit_variance); false keeps pose distances.
    bool whiten = false;
  };
  static const OptionTable<Options>& options();
  static std::vector<ParameterSpec> parameters() { return options().specs(); }
  explicit Pca(const ParameterValues& values);
  explicit Pca(Options options);

  Eigen::MatrixXd fit_transform(const MatrixRef& Y, const std::vector<Eigen::Index>& sequence_starts) override;
  Eigen::Index latent_dim() const override { return d_x_; }
  bool can_transform() const override { return true; }
  Eigen::MatrixXd transform(const MatrixRef& Y) const override;

  void save(StateArchive& archive) const override;
  void load(const StateArchive& archive) override;

  // Fitted state (throw before fit/load).
  const Eigen::RowVectorXd& mean() const;
  const Eigen::MatrixXd& components() const;       // D x d_x, orthonormal columns
  const Eigen::VectorXd& explained_variance() const;  // d_x eigenvalues, descending

 private:
  void require_fitted(const char* what) const;

  Options options_;
  Eigen::Index d_x_ = 2;  // options_.d_x
  bool whiten_ = false;   // options_.whiten

  bool fitted_ = false;
  Eigen::RowVectorXd mean_;
  Eigen::MatrixXd components_;
  Eigen::VectorXd variance_;
};

}  // namespace manitrack::plugins
