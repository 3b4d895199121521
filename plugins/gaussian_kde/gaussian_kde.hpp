// Gaussian kernel density estimate over the latent space: the paper's pose prior
// p(x) = (1/N) sum_i N(x; x_i, H).
//
// Kernel covariance H = (factor * scale)^2 * C, with C the data covariance (N - 1
// denominator; `covariance = diagonal` keeps only its diagonal) and factor chosen by
// `rule`:
//   scott      N^(-1/(d+4))                     (scipy.stats.gaussian_kde's default)
//   silverman  (N (d+2) / 4)^(-1/(d+4))
//   loo        maximises the leave-one-out log-likelihood
//              sum_{i in S} log( 1/(N-1) sum_{j != i} N(x_i; x_j, factor^2 C) )
//              over log(factor) with NLopt LN_BOBYQA, started at Scott's factor, bounds
//              [Scott * 1e-4, Scott * 10], stopping when a step changes log(factor) by
//              less than 1e-4 (xtol_abs) or after 200 evaluations. S is an evenly spaced
//              subset of at most `loo_max_points` rows (every row stays a kernel centre),
//              so one evaluation costs |S| x N kernels rather than N^2.
// With covariance = full this is exactly scipy.stats.gaussian_kde(X.T, bw_method=factor*scale).
//
// Evaluation (`evaluation`), all in log space (log-sum-exp, never underflows to -inf for
// finite queries):
//   exact      sum over all N kernels (O(N) per query).
//   truncated  kernels within (nearest distance + `cutoff`) kernel standard deviations of
//              the query (nanoflann kd-tree in whitened coordinates). Every omitted
//              kernel is at least exp(-cutoff^2 / 2) times the nearest one, so the
//              relative error of the density is below N exp(-cutoff^2 / 2)
//              (cutoff 8: < 1.3e-14 N).
//   grid       2-D and 3-D. The log density is precomputed on a regular grid in
//              whitened coordinates (kernel standard deviation = 1) covering the data's
//              bounding box plus `grid_margin` standard deviations, `grid_resolution`
//              nodes per standard deviation, and interpolated bilinearly (trilinearly in
//              3-D); queries outside the grid use the truncated sum. The grid is filled
//              exactly (to rounding) by GEMMs of per-axis kernel tables, the isotropic
//              kernel being separable in whitened coordinates. The interpolation error of
//              the log density is about (1 / grid_resolution)^2 / 8 times its curvature
//              (in whitened units); fit_report() and the density benchmark give measured
//              figures.
//   auto       (the default) grid for d = 2 and 3, truncated otherwise: the grid costs
//              (extent * grid_resolution)^d nodes, which past 3-D no longer fits in memory,
//              and a truncated sum in d dimensions visits ever more kernels (docs/config.md).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/sdk/capabilities.hpp"
#include "manitrack/sdk/options.hpp"
#include "manitrack/sdk/plugin.hpp"

namespace manitrack::plugins {

class GaussianKde final : public Prior, public ReportsFit {
 public:
  static constexpr const char* kName = "gaussian_kde";
  static constexpr int kStateVersion = 1;

  enum class Rule { Scott, Silverman, Loo };
  enum class Covariance { Full, Diagonal };
  enum class Evaluation { Auto, Exact, Truncated, Grid };

  // Hyper-parameters; each is declared once in options() (name, doc, range or choices), the
  // member initialisers are the defaults.
  struct Options {
    Rule rule = Rule::Scott;                   // see above
    Covariance covariance = Covariance::Full;  // shape of C; full matches scipy
    double scale = 1.0;                        // multiplies the bandwidth factor
    Evaluation evaluation = Evaluation::Auto;  // grid for d = 2, 3; truncated otherwise
    double grid_resolution = 4.0;              // grid nodes per kernel standard deviation
    double grid_margin = 4.0;                  // grid extent beyond the data, in kernel sds
    std::int64_t grid_max_nodes = 4000000;     // memory guard: 8 bytes a node
    double cutoff = 8.0;                       // truncation radius beyond the nearest kernel
    std::int64_t loo_max_points = 1000;        // |S| of rule = loo
  };
  static const OptionTable<Options>& options();
  static std::vector<ParameterSpec> parameters() { return options().specs(); }

  explicit GaussianKde(const ParameterValues& values);
  explicit GaussianKde(Options options);
  ~GaussianKde() override;
  GaussianKde(const GaussianKde&) = delete;
  GaussianKde& operator=(const GaussianKde&) = delete;

  void fit(const MatrixRef& X) override;
  void log_density(const MatrixRef& Xq, Eigen::Ref<Eigen::VectorXd> out) const override;
  using Prior::log_density;
  void sample(Rng& rng, Eigen::Ref<Eigen::MatrixXd> out) const override;
  Eigen::Index dim() const override;

  void save(StateArchive& archive) const override;
  void load(const StateArchive& archive) override;

  // ReportsFit: the fit report (points, rule, factor, evaluation) and the bandwidth factor.
  std::string fit_report() const override;
  std::vector<FitValue> fit_values() const override;

  // Log density by a given method regardless of `evaluation` (for accuracy checks).
  void log_density_exact(const MatrixRef& Xq, Eigen::Ref<Eigen::VectorXd> out) const;
  void log_density_truncated(const MatrixRef& Xq, Eigen::Ref<Eigen::VectorXd> out) const;

  // The evaluation in use for a d-dimensional fit (resolves auto).
  Evaluation evaluation_for(Eigen::Index d) const;

  // Fitted state (throw before fit/load).
  double factor() const;                          // bandwidth factor (before `scale`)
  const Eigen::MatrixXd& kernel_covariance() const;  // H
  Eigen::Index grid_nodes() const;                // 0 unless the evaluation in use is grid

 private:
  struct Index;  // kd-tree over the whitened points (nanoflann), defined in the .cpp
  void require_fitted(const char* what) const;
  // `stored_grid` (load): the grid save() wrote, used instead of filling it when its layout fits.
  void build(const Eigen::MatrixXd& X, const Eigen::MatrixXd& H, double factor,
             const Eigen::MatrixXd* stored_grid = nullptr);
  void build_grid(const Eigen::MatrixXd* stored_grid);  // grid geometry and values_ (evaluation = grid)
  double log_sum_truncated(const double* z) const;  // log sum_j exp(-|z - z_j|^2 / 2)
  double log_sum_exact(const double* z) const;
  void fill_grid_2d();  // values_ from the separable kernel tables (see the .cpp)
  void fill_grid_3d();
  void log_density_grid(const MatrixRef& Xq, Eigen::Ref<Eigen::VectorXd> out) const;
  void whiten(const MatrixRef& Xq, Eigen::MatrixXd& Zq) const;

  Options options_;

  bool fitted_ = false;
  Evaluation evaluation_ = Evaluation::Exact;  // options_.evaluation resolved for the fitted d
  Eigen::MatrixXd points_;     // N x d training points
  Eigen::MatrixXd H_;          // kernel covariance
  Eigen::MatrixXd chol_;       // lower Cholesky factor L of H
  Eigen::MatrixXd Z_;          // N x d whitened points: rows of X L^-T
  double factor_ = 0.0;
  double log_norm_ = 0.0;      // -log N - d/2 log(2 pi) - log det L
  std::string report_;
  std::unique_ptr<Index> index_;
  // Grid (evaluation = grid): values_[(iz * ny_ + iy) * nx_ + ix] = log density at node
  // origin_ + (ix, iy, iz) / grid_resolution in whitened coordinates (nz_ = 1 in 2-D).
  std::vector<double> values_;
  Eigen::Index nx_ = 0, ny_ = 0, nz_ = 0;
  double origin_[3] = {0, 0, 0};
  double spacing_ = 0.0;
};

}  // namespace manitrack::plugins
