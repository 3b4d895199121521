// Gaussian radial-basis-function regression with ridge regularisation.
//
//   f(x) = z_mean + sum_j w_j phi(u(x), c_j),   phi(u, c) = exp(-|u - c|^2 / (2 sigma^2))
//
// u(x) = (x - mean) / sd standardises each input dimension with the training mean and
// standard deviation, so one width sigma (in z-score units) serves inputs of any units.
// Targets are centred (z_mean), so far from the data f returns the training mean.
//
// Weights (rows of W, one per centre, d_out columns):
//  * centres = all (every training row a centre; O(N^3), for N up to a few thousand):
//      W = (K + lambda I)^-1 (Z - z_mean),  K_ij = phi(u_i, u_j)     (Cholesky, LLT)
//  * centres = kmeans | random (M centres): the subset-of-regressors ridge solution
//      W = (Phi^T Phi + lambda K_mm)^-1 Phi^T (Z - z_mean),  Phi_ij = phi(u_i, c_j)
//    (LDLT; it is the RKHS-norm penalty restricted to the span of the centres and equals
//    the first form when the centres are all training rows). A relative jitter of
//    1e-12 * trace / M on the diagonal keeps the factorisation defined when Phi^T Phi is
//    rank deficient.
//
// Tuning (tune = true): sigma and lambda minimise the mean squared error on a seeded
// held-out split (`validation_fraction` of the rows), over (log sigma, log lambda) with
// NLopt LN_BOBYQA started at sigma_0 = mean distance from a centre to its nearest other
// centre and lambda_0 = 1e-3, bounded to sigma in [sigma_0/100, 100 sigma_0], lambda in
// [1e-10, 1e2]; stopped when a step changes both logs by less than 1e-3, the relative
// change of the error falls below 1e-9, or after `max_evaluations` evaluations.
// k-means and random centres are chosen once from all rows' inputs (no targets are
// used, so the held-out error stays honest); with centres = all the centres during
// tuning are the training split's rows. The final weights are then fitted on all rows.
//
// Evaluation (`auto`, the default: grid for input dimension <= 2, else exact): exact
// (dense Phi(Xq) W, blocked) or grid (input dimension <= 3): f
// tabulated on a regular grid over the centres' box padded by 3 sigma and interpolated
// multilinearly; queries outside the grid use the exact sum. Memory nodes * d_out * 4 B.
// Grid spacing = length scale / grid_resolution with length scale = min(sigma, mean
// nearest-centre spacing): a tuned width is often wider than the detail f shows (small
// ridge, large alternating weights), and the centres' spacing bounds that detail.
//
// Fitted state (save/load): standardisation, centres, W, z_mean, sigma, lambda. The
// grid is rebuilt deterministically on load, so predictions are bit-identical.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/sdk/options.hpp"
#include "manitrack/sdk/plugin.hpp"

namespace manitrack::plugins {

class RbfRegression final : public Regressor {
 public:
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  enum class Centres { All, KMeans, Random };
  enum class Evaluation { Auto, Exact, Grid };

  // Hyper-parameters; each is declared once in option_table() (name, doc, range or choices);
  // the member initialisers are the defaults.
  struct Options {
    Centres centres = Centres::KMeans;
    std::int64_t n_centres = 300;        // M for kmeans/random; <= training rows
    bool tune = true;
    double width = 1.0;                  // sigma in z-score units when tune = false
    double ridge = 1e-6;                 // lambda when tune = false
    double validation_fraction = 0.2;    // held-out share for tuning, in (0, 0.9]
    std::int64_t max_evaluations = 100;  // NLopt maxeval
    std::int64_t kmeans_iterations = 50; // Lloyd iterations (stops earlier when stable)
    Evaluation evaluation = Evaluation::Auto;  // grid for d <= 2, else exact
    double grid_resolution = 4.0;        // grid nodes per length scale (see above)
    std::int64_t grid_max_nodes = 65536;
    std::uint64_t seed = 0;              // split, k-means++ and random centres
  };

  struct FitSummary {
    double width = 0.0, ridge = 0.0;     // chosen sigma, lambda
    double start_width = 0.0;            // sigma_0
    double validation_error = 0.0;       // mean squared error on the held-out rows (tune)
    int evaluations = 0;
    int nlopt_result = 0;
    Eigen::Index centres = 0;
    Eigen::Index kmeans_iterations = 0;  // Lloyd iterations run
    Eigen::Index grid_nodes = 0;
    double seconds = 0.0;
  };

  static const OptionTable<Options>& option_table();
  static std::vector<ParameterSpec> parameters() { return option_table().specs(); }
  static Options options_from(const ParameterValues& values);

  explicit RbfRegression(const ParameterValues& values);
  explicit RbfRegression(Options options);
  ~RbfRegression() override;

  void fit(const MatrixRef& X, const MatrixRef& Z) override;
  void predict(const MatrixRef& Xq, Eigen::Ref<Eigen::MatrixXd> out) const override;
  using Regressor::predict;
  Eigen::Index input_dim() const override { return mean_.size(); }
  Eigen::Index output_dim() const override { return W_.cols(); }

  void save(StateArchive& archive) const override;
  void load(const StateArchive& archive) override;

  const Options& options() const { return options_; }
  const FitSummary& fit_summary() const { return summary_; }
  bool fitted() const { return W_.rows() > 0; }
  double width() const { return sigma_; }
  double ridge() const { return lambda_; }
  // Centres in standardised (z-score) input coordinates, M x d.
  const RowMatrix& centres() const { return C_; }

  static constexpr const char* kName = "rbf_regression";
  static constexpr int kStateVersion = 1;

 private:
  struct Grid;

  bool uses_grid(Eigen::Index input_dim) const;  // resolves `auto`
  void require_fitted(const char* what) const;
  void predict_exact(const MatrixRef& Xq, Eigen::Ref<Eigen::MatrixXd> out) const;
  void build_grid();

  Options options_;
  Eigen::RowVectorXd mean_, sd_;   // input standardisation
  RowMatrix C_;                    // M x d centres (standardised)
  Eigen::MatrixXd W_;              // M x d_out weights
  Eigen::RowVectorXd z_mean_;      // 1 x d_out
  double sigma_ = 0.0, lambda_ = 0.0;
  std::unique_ptr<Grid> grid_;
  FitSummary summary_;
};

}  // namespace manitrack::plugins
