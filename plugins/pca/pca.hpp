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

#include <Eigen/Core>

#include "manitrack/sdk/plugin.hpp"

namespace manitrack::plugins {

class Pca final : public Embedder {
 public:
  static constexpr const char* kName = "pca";
  static constexpr int kStateVersion = 1;

  // Parameters (name, default, meaning):
  //   d_x = 2        number of principal components kept (latent dimension).
  //   whiten = false divide each component by its standard deviation, so every latent
  //                  column has unit variance over the training rows (like Laplacian
  //                  Eigenmaps' unit_variance); leave false to keep pose-space distances.
  static std::vector<ParameterSpec> parameters();
  explicit Pca(const ParameterValues& values);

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

  Eigen::Index d_x_ = 2;
  bool whiten_ = false;

  bool fitted_ = false;
  Eigen::RowVectorXd mean_;
  Eigen::MatrixXd components_;
  Eigen::VectorXd variance_;
};

}  // namespace manitrack::plugins
