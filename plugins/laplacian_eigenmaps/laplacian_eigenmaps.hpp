// Laplacian Eigenmaps embedder (Belkin & Niyogi, "Laplacian Eigenmaps for Dimensionality
// Reduction and Data Representation", Neural Computation 15(6), 2003).
//
// Algorithm, as implemented in fit_transform():
//   1. Graph rows: every `subsample`-th frame of each recording (all rows by default).
//   2. k nearest neighbours of each graph row by exact Euclidean distance (blocked GEMM
//      distance tiles: in 60-D a kd-tree prunes nothing). Rows of the same recording
//      within +-`temporal_exclusion` frames are not candidates.
//   3. Union symmetrisation: i~j if j is among i's neighbours or i among j's.
//      Heat-kernel weights W_ij = exp(-|y_i - y_j|^2 / t), t = `t`, or, when t = 0,
//      the mean squared distance over all directed kNN pairs.
//   4. Connectivity: components by union-find; joined according to `connect`
//      (see parameters()); what happened is written to fit_report().
//   5. Generalised problem L v = lambda D v (L = D - W), i.e. the symmetric normalised
//      Laplacian L_sym = I - D^-1/2 W D^-1/2 with v = D^-1/2 u; solved sparsely with
//      Spectra for the d_x smallest eigenvalues above the trivial one (lambda = 0,
//      v = const), which is deflated exactly. Never a dense N x N decomposition.
//   6. Rows skipped by `subsample` get the heat-kernel weighted mean of the raw
//      eigenvector rows of their k nearest graph rows (pose distance, weights
//      exp(-d^2/t)), the Nystrom-style interpolation of the graph embedding.
//   7. Normalisation (see `normalisation`): deterministic sign and scale.
//
// The plugin prints nothing; fit_report() (also saved as state entry "report") says
// which t, how many components, how many join edges, which eigenvalues.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "manitrack/sdk/capabilities.hpp"
#include "manitrack/sdk/options.hpp"
#include "manitrack/sdk/plugin.hpp"

namespace manitrack::plugins {

class LaplacianEigenmaps final : public Embedder, public ReportsFit {
 public:
  static constexpr const char* kName = "laplacian_eigenmaps";
  // Bump when the meaning of a saved entry changes.
  static constexpr int kStateVersion = 1;

  // Hyper-parameters (declared once in options(); the initialisers are the defaults):
  //   k = 10               neighbours per graph row before symmetrisation. Raise it (or use
  //                        temporal_exclusion / subsample) when the graph falls apart into
  //                        per-take chains.
  //   t = 0                heat-kernel width (squared pose distance units); 0 = auto, the
  //                        mean squared kNN distance of the graph. Must be >= 0.
  //   d_x = 2              latent dimension (the paper: 2).
  //   temporal_exclusion = 0  rows of the same recording within +-n frames are never
  //                        neighbours (0 = the paper: any row may be a neighbour). At 30 fps
  //                        a pose's nearest neighbours are its own adjacent frames; a few
  //                        frames of exclusion connect different takes.
  //   subsample = 1        build the graph on every n-th frame of each recording (first
  //                        frame of every recording included); the other rows are
  //                        interpolated (step 6 above). Speeds up large fits.
  //   connect = join       what to do with a disconnected graph: `join` adds, Boruvka-style,
  //                        the shortest allowed edge between components until one remains
  //                        (a minimum spanning forest of the components; the paper's
  //                        "connect the graph", but the few weak edges leave eigenvalues
  //                        near 0, so the first coordinates only say which component);
  //                        `bridge` links every graph row to its k nearest rows in OTHER
  //                        components, weighted exp(-d^2 / t_bridge) with t_bridge the mean
  //                        squared bridge distance (then `join` if still disconnected): the
  //                        components, e.g. styles of one activity, are glued along their
  //                        most similar poses and share the latent coordinates (measured on
  //                        Bandai walk, 7 styles: between-style share of the latent variance
  //                        1.00 with join, 0.001/0.05 with bridge; bench/density/study_real_data);
  //                        `grow` doubles k until connected; `error` throws.
  //   normalisation = unit_variance  `unit_variance`: every latent column has zero mean and
  //                        unit variance (population, over all training rows); `degree`:
  //                        Belkin-Niyogi's v^T D v = 1 scale, no centring. In both, the sign
  //                        makes the entry of largest magnitude of each column positive
  //                        (scikit-learn's deterministic sign rule).
  //   eigensolver = shift_invert  `shift_invert`: Spectra SymEigsShiftSolver on L_sym with a
  //                        sparse LDL^T factorisation, shift -1e-8 (fast and robust when the
  //                        small eigenvalues are clustered, as on long chains); `lanczos`:
  //                        Spectra SymEigsSolver, largest eigenvalues of D^-1/2 W D^-1/2 by
  //                        sparse products only (no factorisation; slow to converge on
  //                        long chains, kept for comparison).
  enum class Connect { Join, Bridge, Grow, Error };
  enum class Normalisation { UnitVariance, Degree };
  enum class Eigensolver { ShiftInvert, Lanczos };
  struct Options {
    int k = 10;
    double t = 0.0;
    int d_x = 2;
    int temporal_exclusion = 0;
    int subsample = 1;
    Connect connect = Connect::Join;
    Normalisation normalisation = Normalisation::UnitVariance;
    Eigensolver eigensolver = Eigensolver::ShiftInvert;
  };
  static const OptionTable<Options>& options();
  static std::vector<ParameterSpec> parameters() { return options().specs(); }
  explicit LaplacianEigenmaps(const ParameterValues& values);
  explicit LaplacianEigenmaps(Options options);

  Eigen::MatrixXd fit_transform(const MatrixRef& Y,
                                const std::vector<Eigen::Index>& sequence_starts) override;
  Eigen::Index latent_dim() const override { return d_x_; }

  void save(StateArchive& archive) const override;
  void load(const StateArchive& archive) override;

  // Fitted state (throw manitrack::Error before fit/load).
  const Eigen::MatrixXd& embedding() const;          // N x d_x, as returned by fit_transform
  const Eigen::VectorXd& eigenvalues() const;        // d_x smallest non-trivial lambda, ascending
  double heat_t() const;                             // t actually used
  std::string fit_report() const override;           // ReportsFit: multi-line summary of the last fit
  // Affinity W of the last fit (graph rows only, symmetric, zero diagonal). Not saved:
  // a diagnostic for tests and for the oracle comparison.
  const Eigen::SparseMatrix<double>& affinity() const { return affinity_; }
  // Training rows that formed the graph (indices into Y), ascending.
  const std::vector<Eigen::Index>& graph_rows() const { return graph_rows_; }

 private:
  void require_fitted(const char* what) const;

  Options options_;
  Eigen::Index d_x_ = 2;  // options_.d_x

  // Fitted state.
  bool fitted_ = false;
  Eigen::MatrixXd embedding_;
  Eigen::VectorXd eigenvalues_;
  double t_used_ = 0.0;
  int k_used_ = 0;
  std::string report_;
  Eigen::SparseMatrix<double> affinity_;
  std::vector<Eigen::Index> graph_rows_;
};

}  // namespace manitrack::plugins
