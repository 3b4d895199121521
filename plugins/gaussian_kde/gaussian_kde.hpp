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
//   grid       2-D only. The log density is precomputed on a regular grid in
//              whitened coordinates (kernel standard deviation = 1) covering the data's
//              bounding box plus `grid_margin` standard deviations, `grid_resolution`
//              nodes per standard deviation, and interpolated bilinearly; queries
//              outside the grid use the truncated sum. The grid is filled exactly (to
//              rounding) by one GEMM of per-axis kernel tables, the isotropic kernel being
//              separable in whitened coordinates. The interpolation error of the
//              log density is about (1 / grid_resolution)^2 / 8 times its curvature
//              (in whitened units); fit_report() and the density benchmark give measured
//              figures.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/sdk/plugin.hpp"

namespace manitrack::plugins {

class GaussianKde final : public Prior {
 public:
  static constexpr const char* kName = "gaussian_kde";
  static constexpr int kStateVersion = 1;

  // Parameters (name, default, meaning):
  //   rule = scott            scott | silverman | loo (see above).
  //   covariance = full       full | diagonal: shape of C. full matches scipy.
  //   scale = 1               multiplies the bandwidth factor (H scales with its square);
  //                           > 0. Below 1 sharpens the prior, above 1 smooths it.
  //   evaluation = grid       exact | truncated | grid. grid needs a 2-D latent space;
  //                           use truncated for other dimensions.
  //   grid_resolution = 4     grid nodes per kernel standard deviation (> 0). Error
  //                           falls with its square; node count grows with it squared.
  //   grid_margin = 4         grid extent beyond the data's bounding box, in kernel
  //                           standard deviations (>= 0).
  //   grid_max_nodes = 4000000  fit fails rather than build a larger grid (memory guard:
  //                           8 bytes a node).
  //   cutoff = 8              truncation radius beyond the nearest kernel, in kernel
  //                           standard deviations (> 0), for truncated and grid.
  //   loo_max_points = 1000   size of the evaluation subset S of rule = loo (>= 2).
  static std::vector<ParameterSpec> parameters();
  explicit GaussianKde(const ParameterValues& values);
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

  // Log density by a given method regardless of `evaluation` (for accuracy checks).
  void log_density_exact(const MatrixRef& Xq, Eigen::Ref<Eigen::VectorXd> out) const;
  void log_density_truncated(const MatrixRef& Xq, Eigen::Ref<Eigen::VectorXd> out) const;

  // Fitted state (throw before fit/load).
  double factor() const;                          // bandwidth factor (before `scale`)
  const Eigen::MatrixXd& kernel_covariance() const;  // H
  const std::string& fit_report() const;
  Eigen::Index grid_nodes() const;                // 0 unless evaluation = grid

 private:
  struct Index;  // kd-tree over the whitened points (nanoflann), defined in the .cpp
  void require_fitted(const char* what) const;
  // `stored_grid` (load): the grid save() wrote, used instead of fill_grid() when its size fits.
  void build(const Eigen::MatrixXd& X, const Eigen::MatrixXd& H, double factor,
             const Eigen::MatrixXd* stored_grid = nullptr);
  double log_sum_truncated(const double* z) const;  // log sum_j exp(-|z - z_j|^2 / 2)
  double log_sum_exact(const double* z) const;
  void fill_grid();  // values_ from the separable kernel tables (see the .cpp)
  void whiten(const MatrixRef& Xq, Eigen::MatrixXd& Zq) const;

  std::string rule_ = "scott";
  std::string covariance_ = "full";
  double scale_ = 1.0;
  std::string evaluation_ = "grid";
  double grid_resolution_ = 4.0;
  double grid_margin_ = 4.0;
  long long grid_max_nodes_ = 4000000;
  double cutoff_ = 8.0;
  long long loo_max_points_ = 1000;

  bool fitted_ = false;
  Eigen::MatrixXd points_;     // N x d training points
  Eigen::MatrixXd H_;          // kernel covariance
  Eigen::MatrixXd chol_;       // lower Cholesky factor L of H
  Eigen::MatrixXd Z_;          // N x d whitened points: rows of X L^-T
  double factor_ = 0.0;
  double log_norm_ = 0.0;      // -log N - d/2 log(2 pi) - log det L
  std::string report_;
  std::unique_ptr<Index> index_;
  // Grid (evaluation = grid): values_[iy * nx_ + ix] = log density at node
  // (origin_ + (ix, iy) / grid_resolution_) in whitened coordinates.
  std::vector<double> values_;
  Eigen::Index nx_ = 0, ny_ = 0;
  double origin_[2] = {0, 0};
  double spacing_ = 0.0;
};

}  // namespace manitrack::plugins
