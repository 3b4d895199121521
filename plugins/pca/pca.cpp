#include "pca/pca.hpp"

#include <cmath>

#include <Eigen/Eigenvalues>

#include "manitrack/sdk/checks.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::plugins {
namespace {

std::string where() { return std::string("plugin '") + Pca::kName + "'"; }

}  // namespace

const OptionTable<Pca::Options>& Pca::options() {
  static const OptionTable<Options> table =
      OptionTable<Options>(kName)
          .integer("d_x", &Options::d_x, "number of principal components kept (latent dimension)", "[1, )")
          .flag("whiten", &Options::whiten,
                "divide each component by its standard deviation (unit-variance latent columns)");
  return table;
}

Pca::Pca(const ParameterValues& values) : Pca(options().parse(values)) {}

Pca::Pca(Options o) : options_(o) {
  options().validate(options_, where());
  d_x_ = static_cast<Eigen::Index>(options_.d_x);
  whiten_ = options_.whiten;
}

Eigen::MatrixXd Pca::fit_transform(const MatrixRef& Y, const std::vector<Eigen::Index>& /*sequence_starts*/) {
  const Eigen::Index N = Y.rows(), D = Y.cols();
  if (D < d_x_)
    throw Error(where() + ": d_x = " + std::to_string(d_x_) + " components need poses of at least " +
                std::to_string(d_x_) + " dimensions, found " + std::to_string(D));
  if (N < 2) throw Error(where() + ": fit needs at least 2 poses, found " + std::to_string(N));
  require_finite(Y, where(), "poses");

  const Eigen::RowVectorXd mu = Y.colwise().mean();
  const Eigen::MatrixXd centred = Y.rowwise() - mu;
  const Eigen::MatrixXd C = (centred.transpose() * centred) / static_cast<double>(N - 1);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(C);
  if (eig.info() != Eigen::Success) throw Error(where() + ": the covariance eigendecomposition failed");
  // Eigen sorts ascending; take the last d_x columns in descending order.
  Eigen::MatrixXd V(D, d_x_);
  Eigen::VectorXd var(d_x_);
  for (Eigen::Index c = 0; c < d_x_; ++c) {
    V.col(c) = eig.eigenvectors().col(D - 1 - c);
    var[c] = std::max(0.0, eig.eigenvalues()[D - 1 - c]);
    Eigen::Index arg = 0;
    V.col(c).cwiseAbs().maxCoeff(&arg);
    if (V(arg, c) < 0) V.col(c) = -V.col(c);
  }
  if (whiten_) {
    for (Eigen::Index c = 0; c < d_x_; ++c)
      if (!(var[c] > 1e-12 * std::max(1.0, var[0])))
        throw Error(where() + ": component " + std::to_string(c) +
                    " has zero variance, so it cannot be whitened; lower d_x or set whiten = false");
  }
  mean_ = mu;
  components_ = V;
  variance_ = var;
  fitted_ = true;
  return transform(Y);
}

Eigen::MatrixXd Pca::transform(const MatrixRef& Y) const {
  require_fitted("transform()");
  if (Y.cols() != components_.rows())
    throw Error(where() + ": transform expects poses of " + std::to_string(components_.rows()) +
                " dimensions (as fitted), found " + std::to_string(Y.cols()));
  require_finite(Y, where(), "poses");
  Eigen::MatrixXd X = (Y.rowwise() - mean_) * components_;
  if (whiten_) X.array().rowwise() /= variance_.transpose().array().sqrt();
  return X;
}

void Pca::require_fitted(const char* what) const {
  if (!fitted_) throw Error(where() + ": " + what + " called before fit_transform() or load()");
}

const Eigen::RowVectorXd& Pca::mean() const {
  require_fitted("mean()");
  return mean_;
}
const Eigen::MatrixXd& Pca::components() const {
  require_fitted("components()");
  return components_;
}
const Eigen::VectorXd& Pca::explained_variance() const {
  require_fitted("explained_variance()");
  return variance_;
}

void Pca::save(StateArchive& archive) const {
  require_fitted("save()");
  archive.plugin = kName;
  archive.state_version = kStateVersion;
  archive.put("mean", Eigen::MatrixXd(mean_));
  archive.put("components", components_);
  archive.put("explained_variance", Eigen::MatrixXd(variance_));
  archive.put("whiten", static_cast<std::int64_t>(whiten_ ? 1 : 0));
}

void Pca::load(const StateArchive& archive) {
  archive.require_version(kName, kStateVersion);
  const Eigen::MatrixXd& mu = archive.get_matrix("mean");
  const Eigen::MatrixXd& V = archive.get_matrix("components");
  const Eigen::MatrixXd& var = archive.get_matrix("explained_variance");
  if (V.cols() != d_x_ || mu.rows() != 1 || mu.cols() != V.rows() || var.rows() != d_x_ || var.cols() != 1)
    throw Error(where() + ": saved state has " + std::to_string(V.cols()) + " components of dimension " +
                std::to_string(V.rows()) + ", this instance has d_x = " + std::to_string(d_x_) +
                " (or the mean/variance entries are inconsistent)");
  if ((archive.get_int("whiten") != 0) != whiten_)
    throw Error(where() + ": saved state was fitted with whiten = " +
                std::string(archive.get_int("whiten") ? "true" : "false") + ", this instance has the opposite");
  mean_ = mu.row(0);
  components_ = V;
  variance_ = var.col(0);
  fitted_ = true;
}

}  // namespace manitrack::plugins
