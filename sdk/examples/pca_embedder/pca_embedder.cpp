// example_pca: principal component analysis as a manitrack Embedder, written the way a
// third party would write a plugin: only <manitrack/sdk.hpp> and Eigen.
//
// fit_transform centres the poses, takes the eigenvectors of the sample covariance with
// the d_x largest eigenvalues (Eigen's SelfAdjointEigenSolver, D x D, fine for pose
// dimensions of a few dozen) and projects. Each axis gets a fixed sign (largest |loading|
// positive) so that refits on the same data give the same embedding.
#include <manitrack/sdk.hpp>

#include <Eigen/Eigenvalues>

namespace {

using manitrack::Error;
using manitrack::ParameterType;

// The pattern every plugin follows: the hyper-parameters in a plain struct (member initialisers
// are the defaults), each declared once in an OptionTable that gives parameters(), parsing and
// validation; input checks from <manitrack/sdk/checks.hpp>; capabilities (here ReportsFit, the
// training summary's line) by deriving from them.
class ExamplePca final : public manitrack::Embedder, public manitrack::ReportsFit {
 public:
  struct Options {
    std::int64_t d_x = 2;
    bool whiten = false;
  };
  static const manitrack::OptionTable<Options>& options() {
    static const manitrack::OptionTable<Options> table =
        manitrack::OptionTable<Options>("example_pca")
            .integer("d_x", &Options::d_x, "number of principal components kept (latent dimension)", "[1, )")
            .flag("whiten", &Options::whiten,
                  "divide each component by its standard deviation; turn on when later stages assume "
                  "unit-variance latent axes");
    return table;
  }
  static std::vector<manitrack::ParameterSpec> parameters() { return options().specs(); }

  explicit ExamplePca(const manitrack::ParameterValues& values)
      : options_(options().parse(values)), d_x_(options_.d_x), whiten_(options_.whiten) {}

  std::string fit_report() const override {
    if (components_.size() == 0) throw Error("example_pca: fit_report called before fit_transform");
    return "example_pca: " + std::to_string(d_x_) + " of " + std::to_string(components_.rows()) + " dimensions kept" +
           (whiten_ ? ", whitened" : "");
  }

  Eigen::MatrixXd fit_transform(const manitrack::MatrixRef& Y, const std::vector<Eigen::Index>&) override {
    if (Y.rows() < 2) throw Error("example_pca: need at least 2 poses to fit, found " + std::to_string(Y.rows()));
    if (Y.cols() < d_x_) {
      throw Error("example_pca: d_x = " + std::to_string(d_x_) + " exceeds the pose dimension " +
                  std::to_string(Y.cols()));
    }
    manitrack::require_finite(Y, "example_pca", "poses");
    mean_ = Y.colwise().mean();
    const Eigen::MatrixXd centred = Y.rowwise() - mean_;
    const Eigen::MatrixXd covariance = centred.transpose() * centred / static_cast<double>(Y.rows() - 1);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(covariance);
    if (solver.info() != Eigen::Success) throw Error("example_pca: eigen decomposition failed");
    // Eigenvalues come in increasing order: the last d_x columns are the leading ones.
    components_.resize(Y.cols(), d_x_);
    for (Eigen::Index j = 0; j < d_x_; ++j) {
      Eigen::VectorXd v = solver.eigenvectors().col(Y.cols() - 1 - j);
      Eigen::Index largest = 0;
      v.cwiseAbs().maxCoeff(&largest);
      if (v(largest) < 0) v = -v;
      const double variance = std::max(solver.eigenvalues()(Y.cols() - 1 - j), 0.0);
      components_.col(j) = whiten_ && variance > 0 ? Eigen::VectorXd(v / std::sqrt(variance)) : v;
    }
    return transform(Y);
  }

  Eigen::Index latent_dim() const override { return d_x_; }
  bool can_transform() const override { return true; }
  Eigen::MatrixXd transform(const manitrack::MatrixRef& Y) const override {
    if (components_.size() == 0) throw Error("example_pca: transform called before fit_transform");
    if (Y.cols() != components_.rows()) {
      throw Error("example_pca: poses have " + std::to_string(Y.cols()) + " columns, fitted on " +
                  std::to_string(components_.rows()));
    }
    return (Y.rowwise() - mean_) * components_;
  }

  void save(manitrack::StateArchive& archive) const override {
    archive.plugin = "example_pca";
    archive.state_version = 1;
    archive.put("mean", Eigen::MatrixXd(mean_));
    archive.put("components", components_);
  }
  void load(const manitrack::StateArchive& archive) override {
    archive.require_version("example_pca", 1);
    mean_ = archive.get_matrix("mean");
    components_ = archive.get_matrix("components");
    if (components_.cols() != d_x_) {
      throw Error("example_pca: saved state has " + std::to_string(components_.cols()) + " components, d_x is " +
                  std::to_string(d_x_));
    }
  }

 private:
  Options options_;
  Eigen::Index d_x_;
  bool whiten_;
  Eigen::RowVectorXd mean_;
  Eigen::MatrixXd components_;  // D x d_x
};

}  // namespace

MANITRACK_REGISTER_PLUGIN(ExamplePca, Embedder, "example_pca", "1.0.0",
                          "example third-party plugin: principal component analysis")
