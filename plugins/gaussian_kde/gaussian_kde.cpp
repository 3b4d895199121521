#include "gaussian_kde/gaussian_kde.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>

#include <Eigen/Cholesky>
#include <nanoflann.hpp>
#include <nlopt.hpp>

#include "manitrack/sdk/checks.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::plugins {
namespace {

constexpr double kLog2Pi = 1.8378770664093454836;
// Kernel exponents are clamped here before exp(): below about -708 exp() returns
// subnormals, which are ~10x slower on x86 and hit every far-away kernel of a small
// bandwidth. Each clamped term adds at most e^-700 ~ 1e-304 to a sum that is >= 1 (the
// nearest kernel contributes exp(0)), so the result is unchanged in double precision.
constexpr double kMinExponent = -700.0;

std::string where() { return std::string("plugin '") + GaussianKde::kName + "'"; }

// nanoflann result set that accumulates sum_j exp(-(d2_j - d2_min) / 2) over the points
// inside the search radius instead of storing them (no allocation per query).
class KernelSum {
 public:
  KernelSum(double radius2, double d2_min) : radius2_(radius2), d2_min_(d2_min) {}
  bool addPoint(double d2, std::size_t /*index*/) {
    if (d2 < radius2_) sum_ += std::exp(std::max(-0.5 * (d2 - d2_min_), kMinExponent));
    return true;
  }
  double worstDist() const { return radius2_; }
  bool full() const { return true; }
  std::size_t size() const { return 0; }
  double sum() const { return sum_; }

 private:
  double radius2_, d2_min_;
  double sum_ = 0.0;
};

// Log-likelihood of leave-one-out at bandwidth factor exp(log_h), points U whitened by
// the data covariance C (so the kernel is N(0, h^2 I) there), evaluated at rows S.
struct LooProblem {
  const Eigen::MatrixXd* U;
  std::vector<Eigen::Index> S;
  double log_det_chol_c;  // log det of chol(C)
  int evaluations = 0;

  double operator()(double log_h) {
    ++evaluations;
    const Eigen::Index n = U->rows(), d = U->cols();
    const double inv_h2 = std::exp(-2.0 * log_h);
    Eigen::ArrayXd d2(n);
    double total = 0;
    for (Eigen::Index i : S) {
      d2.setZero();
      for (Eigen::Index c = 0; c < d; ++c) d2 += (U->col(c).array() - (*U)(i, c)).square();
      d2[i] = std::numeric_limits<double>::infinity();  // leave row i out
      const double m = d2.minCoeff();
      const double s = (-0.5 * inv_h2 * (d2 - m)).max(kMinExponent).exp().sum();
      total += -0.5 * inv_h2 * m + std::log(s);
    }
    const double per_point = -std::log(static_cast<double>(n - 1)) - static_cast<double>(d) * log_h -
                             log_det_chol_c - 0.5 * static_cast<double>(d) * kLog2Pi;
    return total + static_cast<double>(S.size()) * per_point;
  }
};

double nlopt_objective(const std::vector<double>& x, std::vector<double>& /*grad*/, void* data) {
  return (*static_cast<LooProblem*>(data))(x[0]);
}

}  // namespace

struct GaussianKde::Index {
  struct Cloud {
    const Eigen::MatrixXd* Z;
    std::size_t kdtree_get_point_count() const { return static_cast<std::size_t>(Z->rows()); }
    double kdtree_get_pt(std::size_t i, std::size_t d) const {
      return (*Z)(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d));
    }
    template <class BBox>
    bool kdtree_get_bbox(BBox&) const {
      return false;
    }
  };
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>, Cloud, -1,
                                                   std::size_t>;
  Cloud cloud;
  Tree tree;
  explicit Index(const Eigen::MatrixXd& Z)
      : cloud{&Z}, tree(static_cast<int>(Z.cols()), cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {}
};

const OptionTable<GaussianKde::Options>& GaussianKde::options() {
  static const OptionTable<Options> table =
      OptionTable<Options>(kName)
          .choice("rule", &Options::rule, {{"scott", Rule::Scott}, {"silverman", Rule::Silverman}, {"loo", Rule::Loo}},
                  "bandwidth factor: scott, silverman, or loo (NLopt LN_BOBYQA on the leave-one-out likelihood)")
          .choice("covariance", &Options::covariance, {{"full", Covariance::Full}, {"diagonal", Covariance::Diagonal}},
                  "kernel shape: full data covariance (as scipy) or its diagonal")
          .real("scale", &Options::scale, "multiplies the bandwidth factor (> 0); < 1 sharpens the prior", "(0, )")
          .choice("evaluation", &Options::evaluation,
                  {{"auto", Evaluation::Auto},
                   {"exact", Evaluation::Exact},
                   {"truncated", Evaluation::Truncated},
                   {"grid", Evaluation::Grid}},
                  "auto: grid for 2-D and 3-D latent spaces, truncated otherwise; exact sum; truncated sum "
                  "(kd-tree); grid (2-D, 3-D: interpolated precomputed log density)")
          .real("grid_resolution", &Options::grid_resolution, "grid nodes per kernel standard deviation (> 0)", "(0, )")
          .real("grid_margin", &Options::grid_margin,
                "grid extent beyond the data's bounding box, in kernel standard deviations (>= 0)", "[0, )")
          .integer("grid_max_nodes", &Options::grid_max_nodes, "fit fails rather than build a larger grid", "[4, )")
          .real("cutoff", &Options::cutoff,
                "truncation radius beyond the nearest kernel, in kernel standard deviations (> 0)", "(0, )")
          .integer("loo_max_points", &Options::loo_max_points,
                   "rule = loo: evaluate the leave-one-out likelihood at most at this many evenly spaced rows (>= 2)",
                   "[2, )");
  return table;
}

GaussianKde::GaussianKde(const ParameterValues& values) : GaussianKde(options().parse(values)) {}

GaussianKde::GaussianKde(Options o) : options_(o) { options().validate(options_, where()); }

GaussianKde::Evaluation GaussianKde::evaluation_for(Eigen::Index d) const {
  if (options_.evaluation != Evaluation::Auto) return options_.evaluation;
  return d == 2 || d == 3 ? Evaluation::Grid : Evaluation::Truncated;
}

GaussianKde::~GaussianKde() = default;

void GaussianKde::fit(const MatrixRef& X) {
  fitted_ = false;
  const Eigen::Index n = X.rows(), d = X.cols();
  if (d < 1) throw Error(where() + ": fit needs points with at least one column, found 0");
  if (n < d + 1)
    throw Error(where() + ": fit needs more points than dimensions to estimate a covariance, found " +
                std::to_string(n) + " points in " + std::to_string(d) + " dimensions");
  require_finite(X, where(), "fit points");
  if (evaluation_for(d) == Evaluation::Grid && d != 2 && d != 3)
    throw Error(where() + ": evaluation = grid supports 2-D and 3-D latent spaces only, found d = " +
                std::to_string(d) + "; set evaluation = truncated (or exact, or auto)");

  const Eigen::MatrixXd centred = X.rowwise() - X.colwise().mean();
  Eigen::MatrixXd C = centred.transpose() * centred / static_cast<double>(n - 1);
  if (options_.covariance == Covariance::Diagonal) C = Eigen::MatrixXd(C.diagonal().asDiagonal());
  Eigen::LLT<Eigen::MatrixXd> llt(C);
  if (llt.info() != Eigen::Success || !(llt.matrixL().toDenseMatrix().diagonal().array() > 0).all())
    throw Error(where() + ": the covariance of the fit points is singular (points on a line or plane, or all "
                          "identical); a kernel density needs full-dimensional data");

  const double dd = static_cast<double>(d), nn = static_cast<double>(n);
  const double scott = std::pow(nn, -1.0 / (dd + 4.0));
  double factor = scott;
  std::ostringstream report;
  const std::map<std::string, std::string> named = options().print(options_);
  report << "gaussian_kde: " << n << " points in " << d << "-D, covariance " << named.at("covariance") << ", rule "
         << named.at("rule");
  if (options_.rule == Rule::Silverman) {
    factor = std::pow(nn * (dd + 2.0) / 4.0, -1.0 / (dd + 4.0));
  } else if (options_.rule == Rule::Loo) {
    // Exact duplicates make the leave-one-out likelihood unbounded as the bandwidth -> 0.
    const auto [first, second] = first_identical_rows(X);
    if (first >= 0)
      throw Error(where() + ": rows " + std::to_string(first) + " and " + std::to_string(second) +
                  " are identical; the leave-one-out likelihood is unbounded with duplicate points; remove "
                  "duplicates or use rule = scott|silverman");
    const Eigen::MatrixXd U =
        llt.matrixL().solve(X.transpose()).transpose();  // rows whitened by the data covariance
    LooProblem problem{&U, {}, llt.matrixL().toDenseMatrix().diagonal().array().log().sum()};
    const Eigen::Index m = std::min<Eigen::Index>(n, options_.loo_max_points);
    for (Eigen::Index j = 0; j < m; ++j) problem.S.push_back(j * n / m);
    nlopt::opt opt(nlopt::LN_BOBYQA, 1);
    const double lo = std::log(scott * 1e-4), hi = std::log(scott * 10.0);
    opt.set_lower_bounds(std::vector<double>{lo});
    opt.set_upper_bounds(std::vector<double>{hi});
    opt.set_max_objective(nlopt_objective, &problem);
    opt.set_xtol_abs(1e-4);
    opt.set_maxeval(200);
    opt.set_initial_step(0.5);
    std::vector<double> x{std::log(scott)};
    double best = 0;
    try {
      opt.optimize(x, best);
    } catch (const std::exception& e) {
      throw Error(where() + ": NLopt LN_BOBYQA failed while maximising the leave-one-out likelihood: " + e.what());
    }
    if (x[0] < lo + 1e-3 || x[0] > hi - 1e-3)
      throw Error(where() + ": the leave-one-out bandwidth factor ran to its bound (" + std::to_string(std::exp(x[0])) +
                  ", Scott's factor " + std::to_string(scott) +
                  "); the points are nearly duplicated or clustered; use rule = scott|silverman");
    factor = std::exp(x[0]);
    report << " (NLopt LN_BOBYQA on log factor, " << problem.evaluations << " evaluations on " << m
           << " rows, mean LOO log-likelihood " << best / static_cast<double>(m) << ", Scott's factor " << scott
           << ")";
  }
  const double f = factor * options_.scale;
  report << ", factor " << factor << ", scale " << options_.scale << ", evaluation " << named.at("evaluation");
  if (options_.evaluation == Evaluation::Auto) report << (evaluation_for(d) == Evaluation::Grid ? " (grid)" : " (truncated)");
  report_ = report.str();
  build(X, f * f * C, factor);
}

void GaussianKde::build(const Eigen::MatrixXd& X, const Eigen::MatrixXd& H, double factor,
                        const Eigen::MatrixXd* stored_grid) {
  const Eigen::Index n = X.rows(), d = X.cols();
  Eigen::LLT<Eigen::MatrixXd> llt(H);
  if (llt.info() != Eigen::Success)
    throw Error(where() + ": the kernel covariance is not positive definite");
  points_ = X;
  H_ = H;
  chol_ = llt.matrixL();
  Z_ = chol_.triangularView<Eigen::Lower>().solve(X.transpose()).transpose();
  factor_ = factor;
  log_norm_ = -std::log(static_cast<double>(n)) - 0.5 * static_cast<double>(d) * kLog2Pi -
              chol_.diagonal().array().log().sum();
  index_ = std::make_unique<Index>(Z_);
  values_.clear();
  nx_ = ny_ = nz_ = 0;
  spacing_ = 0;
  evaluation_ = evaluation_for(d);
  if (evaluation_ == Evaluation::Grid) build_grid(stored_grid);
  fitted_ = true;
}

void GaussianKde::build_grid(const Eigen::MatrixXd* stored_grid) {
  const Eigen::Index d = Z_.cols();
  if (d != 2 && d != 3)
    throw Error(where() + ": evaluation = grid supports 2-D and 3-D latent spaces only, found d = " +
                std::to_string(d) + "; set evaluation = truncated (or exact, or auto)");
  spacing_ = 1.0 / options_.grid_resolution;
  const Eigen::RowVectorXd lo = Z_.colwise().minCoeff(), hi = Z_.colwise().maxCoeff();
  double cells[3] = {0, 0, 0}, nodes = 1;
  for (Eigen::Index c = 0; c < d; ++c) {
    origin_[c] = lo[c] - options_.grid_margin;
    cells[c] = std::ceil((hi[c] - lo[c] + 2 * options_.grid_margin) / spacing_);
    nodes *= cells[c] + 1;
  }
  if (nodes > static_cast<double>(options_.grid_max_nodes))
    throw Error(where() + ": the density grid would need " + std::to_string(nodes) +
                " nodes, more than grid_max_nodes = " + std::to_string(options_.grid_max_nodes) +
                " (the bandwidth is small relative to the data's extent); lower grid_resolution or "
                "grid_margin, raise grid_max_nodes, or use evaluation = truncated");
  nx_ = static_cast<Eigen::Index>(cells[0]) + 1;
  ny_ = static_cast<Eigen::Index>(cells[1]) + 1;
  nz_ = d == 3 ? static_cast<Eigen::Index>(cells[2]) + 1 : 1;
  // A stored grid of exactly this layout (nx x ny*nz, load) holds the numbers fill_grid_*()
  // computed at fit: filling it is most of the work of loading a density.
  if (stored_grid && stored_grid->rows() == nx_ && stored_grid->cols() == ny_ * nz_) {
    values_.assign(stored_grid->data(), stored_grid->data() + stored_grid->size());
    return;
  }
  values_.resize(static_cast<std::size_t>(nx_ * ny_ * nz_));
  if (d == 2) fill_grid_2d();
  else fill_grid_3d();
}

// In whitened coordinates the kernel is N(0, I), so it factorises over the two axes:
//   sum_j exp(-|g - z_j|^2 / 2) = sum_j a_j(g_x) b_j(g_y),
// and the whole grid is one matrix product A^T B of per-axis kernel tables (N x nx and
// N x ny), O((nx + ny) N) exponentials and a GEMM instead of nx ny N exponentials. Each
// table column is scaled by its own largest entry (the nearest point along that axis),
// and the scale is added back in log space. A node whose scaled sum is below 1e-280
// (its dominant kernels are not the per-axis nearest ones, far from the data) is
// recomputed by the truncated kd-tree sum, so no node loses precision to underflow.
void GaussianKde::fill_grid_2d() {
  constexpr Eigen::Index kTileX = 128, kTileY = 256;  // tables of 128-256 columns x N
  const Eigen::Index n = Z_.rows();
  auto table = [&](Eigen::Index axis, Eigen::Index first, Eigen::Index count, Eigen::MatrixXd& T,
                   Eigen::VectorXd& log_scale) {
    T.resize(n, count);
    log_scale.resize(count);
    for (Eigen::Index i = 0; i < count; ++i) {
      const double g = origin_[axis] + static_cast<double>(first + i) * spacing_;
      auto col = T.col(i).array();
      col = (Z_.col(axis).array() - g).square();
      const double m = col.minCoeff();
      col = (-0.5 * (col - m)).max(kMinExponent).exp();
      log_scale[i] = -0.5 * m;
    }
  };
  Eigen::MatrixXd A, B, G;
  Eigen::VectorXd la, lb;
  for (Eigen::Index x0 = 0; x0 < nx_; x0 += kTileX) {
    const Eigen::Index cx = std::min(kTileX, nx_ - x0);
    table(0, x0, cx, A, la);
    for (Eigen::Index y0 = 0; y0 < ny_; y0 += kTileY) {
      const Eigen::Index cy = std::min(kTileY, ny_ - y0);
      table(1, y0, cy, B, lb);
      G.noalias() = A.transpose() * B;
      for (Eigen::Index j = 0; j < cy; ++j)
        for (Eigen::Index i = 0; i < cx; ++i) {
          const double sum = G(i, j);
          double v;
          if (sum > 1e-280) {
            v = std::log(sum) + la[i] + lb[j];
          } else {
            const double z[2] = {origin_[0] + static_cast<double>(x0 + i) * spacing_,
                                 origin_[1] + static_cast<double>(y0 + j) * spacing_};
            v = log_sum_truncated(z);
          }
          values_[static_cast<std::size_t>((y0 + j) * nx_ + x0 + i)] = v + log_norm_;
        }
    }
  }
}

// 3-D: the same factorisation over three axes, sum_j a_j(g_x) b_j(g_y) c_j(g_z): for each z
// slice the kernel table of x is weighted by that slice's z column and multiplied with the y
// table (one GEMM of nx x N by N x ny per slice), so the fill costs nx ny nz N multiply-adds and
// (nx + ny + nz) N exponentials. Scaling and the underflow fallback are as in 2-D.
void GaussianKde::fill_grid_3d() {
  const Eigen::Index n = Z_.rows();
  auto table = [&](Eigen::Index axis, Eigen::Index count, Eigen::MatrixXd& T, Eigen::VectorXd& log_scale) {
    T.resize(n, count);
    log_scale.resize(count);
    for (Eigen::Index i = 0; i < count; ++i) {
      const double g = origin_[axis] + static_cast<double>(i) * spacing_;
      auto col = T.col(i).array();
      col = (Z_.col(axis).array() - g).square();
      const double m = col.minCoeff();
      col = (-0.5 * (col - m)).max(kMinExponent).exp();
      log_scale[i] = -0.5 * m;
    }
  };
  Eigen::MatrixXd A, B, C, Aw, G;
  Eigen::VectorXd la, lb, lc;
  table(0, nx_, A, la);
  table(1, ny_, B, lb);
  table(2, nz_, C, lc);
  for (Eigen::Index k = 0; k < nz_; ++k) {
    Aw = A.array().colwise() * C.col(k).array();
    G.noalias() = Aw.transpose() * B;  // nx x ny
    for (Eigen::Index j = 0; j < ny_; ++j)
      for (Eigen::Index i = 0; i < nx_; ++i) {
        const double sum = G(i, j);
        double v;
        if (sum > 1e-280) {
          v = std::log(sum) + la[i] + lb[j] + lc[k];
        } else {
          const double z[3] = {origin_[0] + static_cast<double>(i) * spacing_,
                               origin_[1] + static_cast<double>(j) * spacing_,
                               origin_[2] + static_cast<double>(k) * spacing_};
          v = log_sum_truncated(z);
        }
        values_[static_cast<std::size_t>((k * ny_ + j) * nx_ + i)] = v + log_norm_;
      }
  }
}

double GaussianKde::log_sum_truncated(const double* z) const {
  std::size_t nearest = 0;
  double d2_min = 0;
  index_->tree.knnSearch(z, 1, &nearest, &d2_min);
  const double r = std::sqrt(d2_min) + options_.cutoff;
  KernelSum sum(r * r, d2_min);
  index_->tree.findNeighbors(sum, z, nanoflann::SearchParams(32, 0.0f, false));
  return -0.5 * d2_min + std::log(sum.sum());
}

double GaussianKde::log_sum_exact(const double* z) const {
  Eigen::ArrayXd d2 = Eigen::ArrayXd::Zero(Z_.rows());
  for (Eigen::Index c = 0; c < Z_.cols(); ++c) d2 += (Z_.col(c).array() - z[c]).square();
  const double m = d2.minCoeff();
  return -0.5 * m + std::log((-0.5 * (d2 - m)).max(kMinExponent).exp().sum());
}

void GaussianKde::whiten(const MatrixRef& Xq, Eigen::MatrixXd& Zq) const {
  if (Xq.cols() != points_.cols())
    throw Error(where() + ": log_density expects points of dimension " + std::to_string(points_.cols()) +
                ", found " + std::to_string(Xq.cols()));
  for (Eigen::Index c = 0; c < Xq.cols(); ++c)
    for (Eigen::Index r = 0; r < Xq.rows(); ++r)
      if (std::isnan(Xq(r, c)))
        throw Error(where() + ": log_density query row " + std::to_string(r) + ", column " + std::to_string(c) +
                    " is NaN");
  // d x m, column-major: each whitened query is one contiguous column.
  Zq = chol_.triangularView<Eigen::Lower>().solve(Xq.transpose());  // d x m: column q = query q
}

namespace {
bool all_finite(const double* z, Eigen::Index d) {
  for (Eigen::Index c = 0; c < d; ++c)
    if (!std::isfinite(z[c])) return false;
  return true;
}
}  // namespace

void GaussianKde::log_density_exact(const MatrixRef& Xq, Eigen::Ref<Eigen::VectorXd> out) const {
  require_fitted("log_density()");
  Eigen::MatrixXd Zq;
  whiten(Xq, Zq);
  for (Eigen::Index q = 0; q < Xq.rows(); ++q) {
    const double* z = Zq.col(q).data();
    out[q] = all_finite(z, Zq.rows()) ? log_sum_exact(z) + log_norm_ : -std::numeric_limits<double>::infinity();
  }
}

void GaussianKde::log_density_truncated(const MatrixRef& Xq, Eigen::Ref<Eigen::VectorXd> out) const {
  require_fitted("log_density()");
  Eigen::MatrixXd Zq;
  whiten(Xq, Zq);
  for (Eigen::Index q = 0; q < Xq.rows(); ++q) {
    const double* z = Zq.col(q).data();
    out[q] = all_finite(z, Zq.rows()) ? log_sum_truncated(z) + log_norm_ : -std::numeric_limits<double>::infinity();
  }
}

void GaussianKde::log_density(const MatrixRef& Xq, Eigen::Ref<Eigen::VectorXd> out) const {
  require_fitted("log_density()");
  if (out.size() != Xq.rows())
    throw Error(where() + ": log_density output has " + std::to_string(out.size()) + " entries for " +
                std::to_string(Xq.rows()) + " query rows");
  switch (evaluation_) {
    case Evaluation::Exact: return log_density_exact(Xq, out);
    case Evaluation::Truncated: return log_density_truncated(Xq, out);
    default: return log_density_grid(Xq, out);
  }
}

void GaussianKde::log_density_grid(const MatrixRef& Xq, Eigen::Ref<Eigen::VectorXd> out) const {
  Eigen::MatrixXd Zq;
  whiten(Xq, Zq);
  const double inv = 1.0 / spacing_;
  const Eigen::Index d = Zq.rows();
  for (Eigen::Index q = 0; q < Xq.rows(); ++q) {
    const double* z = Zq.col(q).data();
    const double fx = (z[0] - origin_[0]) * inv, fy = (z[1] - origin_[1]) * inv;
    const double fz = d == 3 ? (z[2] - origin_[2]) * inv : 0.0;
    // Inside the grid (comparisons are false for inf, so those fall through).
    const bool inside = fx >= 0 && fy >= 0 && fx < static_cast<double>(nx_ - 1) && fy < static_cast<double>(ny_ - 1) &&
                        (d == 2 || (fz >= 0 && fz < static_cast<double>(nz_ - 1)));
    if (!inside) {
      out[q] = all_finite(z, d) ? log_sum_truncated(z) + log_norm_ : -std::numeric_limits<double>::infinity();
      continue;
    }
    const auto ix = static_cast<Eigen::Index>(fx), iy = static_cast<Eigen::Index>(fy);
    const double ax = fx - static_cast<double>(ix), ay = fy - static_cast<double>(iy);
    const double* v0 = values_.data() + iy * nx_ + ix;
    const double* v1 = v0 + nx_;
    if (d == 2) {
      out[q] = (1 - ay) * ((1 - ax) * v0[0] + ax * v0[1]) + ay * ((1 - ax) * v1[0] + ax * v1[1]);
      continue;
    }
    const auto iz = static_cast<Eigen::Index>(fz);
    const double az = fz - static_cast<double>(iz);
    const Eigen::Index slice = nx_ * ny_;
    const double* w0 = v0 + iz * slice;  // lower z slice
    const double* w1 = w0 + nx_;
    const double* u0 = w0 + slice;       // upper z slice
    const double* u1 = u0 + nx_;
    const double lower = (1 - ay) * ((1 - ax) * w0[0] + ax * w0[1]) + ay * ((1 - ax) * w1[0] + ax * w1[1]);
    const double upper = (1 - ay) * ((1 - ax) * u0[0] + ax * u0[1]) + ay * ((1 - ax) * u1[0] + ax * u1[1]);
    out[q] = (1 - az) * lower + az * upper;
  }
}

void GaussianKde::sample(Rng& rng, Eigen::Ref<Eigen::MatrixXd> out) const {
  require_fitted("sample()");
  if (out.cols() != points_.cols())
    throw Error(where() + ": sample output has " + std::to_string(out.cols()) + " columns, the density is " +
                std::to_string(points_.cols()) + "-D");
  std::uniform_int_distribution<Eigen::Index> pick(0, points_.rows() - 1);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Eigen::VectorXd e(points_.cols());
  for (Eigen::Index r = 0; r < out.rows(); ++r) {
    const Eigen::Index i = pick(rng);
    for (Eigen::Index c = 0; c < e.size(); ++c) e[c] = gauss(rng);
    out.row(r) = points_.row(i) + (chol_.triangularView<Eigen::Lower>() * e).transpose();
  }
}

Eigen::Index GaussianKde::dim() const {
  require_fitted("dim()");
  return points_.cols();
}

double GaussianKde::factor() const {
  require_fitted("factor()");
  return factor_;
}
const Eigen::MatrixXd& GaussianKde::kernel_covariance() const {
  require_fitted("kernel_covariance()");
  return H_;
}
std::string GaussianKde::fit_report() const {
  require_fitted("fit_report()");
  return report_;
}
std::vector<FitValue> GaussianKde::fit_values() const {
  require_fitted("fit_values()");
  return {{"factor", Eigen::VectorXd::Constant(1, factor_)}};
}
Eigen::Index GaussianKde::grid_nodes() const {
  require_fitted("grid_nodes()");
  return nx_ * ny_ * nz_;
}

void GaussianKde::require_fitted(const char* what) const {
  if (!fitted_) throw Error(where() + ": " + what + " called before fit() or load()");
}

void GaussianKde::save(StateArchive& archive) const {
  require_fitted("save()");
  archive.plugin = kName;
  archive.state_version = kStateVersion;
  archive.put("points", points_);
  archive.put("kernel_covariance", H_);
  archive.put("factor", factor_);
  archive.put("report", report_);
  // The grid (nx x ny*nz, small next to the regressions' rows) is stored: the same numbers.
  if (!values_.empty())
    archive.put("grid", Eigen::MatrixXd(Eigen::Map<const Eigen::MatrixXd>(values_.data(), nx_, ny_ * nz_)));
}

void GaussianKde::load(const StateArchive& archive) {
  archive.require_version(kName, kStateVersion);
  const Eigen::MatrixXd& X = archive.get_matrix("points");
  const Eigen::MatrixXd& H = archive.get_matrix("kernel_covariance");
  if (X.cols() < 1 || X.rows() < 1 || H.rows() != X.cols() || H.cols() != X.cols() || !X.allFinite() ||
      !H.allFinite())
    throw Error(where() + ": saved 'points' (" + std::to_string(X.rows()) + " x " + std::to_string(X.cols()) +
                ") and 'kernel_covariance' (" + std::to_string(H.rows()) + " x " + std::to_string(H.cols()) +
                ") are inconsistent or not finite");
  const double factor = archive.get_real("factor");
  const std::string report = archive.get_string("report");
  fitted_ = false;
  // The stored grid is used when it has the layout build() lays out (files written before it
  // was stored, or another evaluation, fill it again: the same numbers).
  const Eigen::MatrixXd* grid = archive.has("grid") ? &archive.get_matrix("grid") : nullptr;
  build(X, H, factor, grid);
  report_ = report;
}

}  // namespace manitrack::plugins
