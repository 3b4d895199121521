#include "rbf_regression/rbf_regression.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

#include <Eigen/Cholesky>
#include <nlopt.hpp>

#include "manitrack/plugins/common/regular_grid.hpp"
#include "manitrack/sdk/checks.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::plugins {
namespace {

using RowMatrix = RbfRegression::RowMatrix;

constexpr Eigen::Index kMinRows = 5;
// Query rows per block of the dense evaluation (block x M features in memory).
constexpr Eigen::Index kBlock = 256;

[[noreturn]] void fail(const std::string& message) {
  throw Error(std::string(RbfRegression::kName) + ": " + message);
}

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

void require_finite(const MatrixRef& M, const char* name) {
  if (M.allFinite()) return;
  for (Eigen::Index i = 0; i < M.rows(); ++i)
    for (Eigen::Index j = 0; j < M.cols(); ++j)
      if (!std::isfinite(M(i, j)))
        fail(std::string(name) + " must be finite, found " + fmt(M(i, j)) + " at row " +
             std::to_string(i) + ", column " + std::to_string(j));
}

// Uniform double in [0, 1) from the generator's raw bits (portable, unlike
// std::uniform_real_distribution, whose algorithm the standard leaves open).
double uniform01(Rng& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// Phi_ij = exp(-|u_i - c_j|^2 / (2 sigma^2)) for the rows of U and C.
Eigen::MatrixXd features(const RowMatrix& U, const RowMatrix& C, double sigma) {
  Eigen::MatrixXd D2 = -2.0 * (U * C.transpose());
  D2.colwise() += U.rowwise().squaredNorm();
  D2.rowwise() += C.rowwise().squaredNorm().transpose();
  return (D2.array().max(0.0) * (-0.5 / (sigma * sigma))).exp().matrix();
}

RowMatrix rows_of(const RowMatrix& M, const std::vector<Eigen::Index>& rows) {
  RowMatrix out(static_cast<Eigen::Index>(rows.size()), M.cols());
  for (std::size_t i = 0; i < rows.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = M.row(rows[i]);
  return out;
}

// k-means++ seeding then Lloyd iterations, all seeded; empty clusters are re-seeded at
// the row farthest from its centre. Returns the centres; `iterations` gets the count.
RowMatrix kmeans(const RowMatrix& U, Eigen::Index k, Eigen::Index max_iterations, Rng& rng,
                 Eigen::Index& iterations) {
  const Eigen::Index n = U.rows();
  RowMatrix C(k, U.cols());
  Eigen::VectorXd nearest = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity());
  Eigen::Index pick = static_cast<Eigen::Index>(rng() % static_cast<std::uint64_t>(n));
  for (Eigen::Index j = 0; j < k; ++j) {
    C.row(j) = U.row(pick);
    nearest = nearest.cwiseMin((U.rowwise() - C.row(j)).rowwise().squaredNorm());
    const double total = nearest.sum();
    if (j + 1 == k) break;
    if (!(total > 0)) {  // fewer distinct rows than k: callers check duplicates first
      pick = static_cast<Eigen::Index>(rng() % static_cast<std::uint64_t>(n));
      continue;
    }
    double target = uniform01(rng) * total, run = 0.0;
    pick = n - 1;
    for (Eigen::Index i = 0; i < n; ++i) {
      run += nearest(i);
      if (run > target) { pick = i; break; }
    }
  }
  std::vector<Eigen::Index> label(static_cast<std::size_t>(n), -1);
  iterations = 0;
  for (Eigen::Index it = 0; it < max_iterations; ++it) {
    ++iterations;
    Eigen::MatrixXd D2 = -2.0 * (U * C.transpose());
    D2.rowwise() += C.rowwise().squaredNorm().transpose();
    bool changed = false;
    Eigen::VectorXd dist(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      Eigen::Index best = 0;
      dist(i) = D2.row(i).minCoeff(&best) + U.row(i).squaredNorm();
      if (label[static_cast<std::size_t>(i)] != best) { label[static_cast<std::size_t>(i)] = best; changed = true; }
    }
    if (!changed && it > 0) break;
    RowMatrix sum = RowMatrix::Zero(k, U.cols());
    Eigen::VectorXd count = Eigen::VectorXd::Zero(k);
    for (Eigen::Index i = 0; i < n; ++i) {
      sum.row(label[static_cast<std::size_t>(i)]) += U.row(i);
      count(label[static_cast<std::size_t>(i)]) += 1;
    }
    for (Eigen::Index j = 0; j < k; ++j) {
      if (count(j) > 0) {
        C.row(j) = sum.row(j) / count(j);
      } else {
        Eigen::Index far = 0;
        dist.maxCoeff(&far);
        C.row(j) = U.row(far);
        dist(far) = 0;
      }
    }
  }
  return C;
}

// Mean distance from each centre to its nearest other centre: the spacing of the
// centres, a natural starting width.
double mean_nearest_distance(const RowMatrix& C) {
  Eigen::MatrixXd D2 = -2.0 * (C * C.transpose());
  D2.colwise() += C.rowwise().squaredNorm();
  D2.rowwise() += C.rowwise().squaredNorm().transpose();
  D2.diagonal().setConstant(std::numeric_limits<double>::infinity());
  double total = 0;
  for (Eigen::Index i = 0; i < C.rows(); ++i) total += std::sqrt(std::max(0.0, D2.row(i).minCoeff()));
  return total / static_cast<double>(C.rows());
}

// Ridge weights for centred targets Zc. `all` marks the centres-are-the-rows form.
// Returns false when the factorisation fails or the weights are not finite.
bool solve_weights(const RowMatrix& U, const RowMatrix& C, const Eigen::MatrixXd& Zc, double sigma,
                   double lambda, bool all, Eigen::MatrixXd& W) {
  if (all) {
    Eigen::MatrixXd K = features(U, U, sigma);
    K.diagonal().array() += lambda;
    Eigen::LLT<Eigen::MatrixXd> llt(K);
    if (llt.info() != Eigen::Success) return false;
    W = llt.solve(Zc);
  } else {
    const Eigen::MatrixXd Phi = features(U, C, sigma);
    Eigen::MatrixXd A = features(C, C, sigma) * lambda;
    // A = lambda K_mm + Phi^T Phi; only the lower triangle is formed, which is all
    // LDLT<..., Lower> reads.
    A.selfadjointView<Eigen::Lower>().rankUpdate(Phi.transpose());
    A.diagonal().array() += 1e-12 * A.trace() / static_cast<double>(A.rows());
    Eigen::LDLT<Eigen::MatrixXd> ldlt(A);
    if (ldlt.info() != Eigen::Success) return false;
    W = ldlt.solve(Phi.transpose() * Zc);
  }
  return W.allFinite();
}

}  // namespace

struct RbfRegression::Grid {
  RegularGrid grid;
};

const OptionTable<RbfRegression::Options>& RbfRegression::option_table() {
  static const OptionTable<Options> table =
      OptionTable<Options>(kName)
          .choice("centres", &Options::centres,
                  {{"kmeans", Centres::KMeans}, {"random", Centres::Random}, {"all", Centres::All}},
                  "kmeans: n_centres k-means centres (default, O(N M^2)); random: a seeded subset of rows; "
                  "all: every row (exact kernel ridge, O(N^3), N up to a few thousand)")
          .integer("n_centres", &Options::n_centres,
                   "number of centres M for kmeans/random; more follows finer detail at O(M^2) memory", "[1, )")
          .flag("tune", &Options::tune,
                "tune width and ridge by NLopt LN_BOBYQA on a held-out split; false uses `width` and `ridge`")
          .real("width", &Options::width, "Gaussian std sigma in z-score input units, used when tune = false", "(0, )")
          .real("ridge", &Options::ridge, "ridge lambda, used when tune = false; raise when the data are noisy", "(0, )")
          .real("validation_fraction", &Options::validation_fraction, "share of rows held out for tuning, in (0, 0.9]",
                "(0, 0.9]")
          .integer("max_evaluations", &Options::max_evaluations, "NLopt stop: at most this many held-out evaluations",
                   "[1, 2147483647]")  // NLopt's maxeval is an int
          .integer("kmeans_iterations", &Options::kmeans_iterations,
                   "cap on Lloyd iterations (stops earlier when stable)", "[1, 2147483647]")
          .choice("evaluation", &Options::evaluation,
                  {{"auto", Evaluation::Auto}, {"exact", Evaluation::Exact}, {"grid", Evaluation::Grid}},
                  "auto: grid for input dim <= 2 (latent spaces), else exact; exact: dense Phi(Xq) W; "
                  "grid: interpolated table, input dim <= 3 (fast tracker path)")
          .real("grid_resolution", &Options::grid_resolution,
                "grid nodes per length scale min(width, centre spacing) (evaluation = grid); error falls with its "
                "square",
                "(0, )")
          .integer("grid_max_nodes", &Options::grid_max_nodes,
                   "cap on grid nodes (memory = nodes * outputs * 4 bytes); spacing grows when it binds", "[8, )")
          .integer("seed", &Options::seed, "seed of the held-out split, k-means++ and random centres", "[0, )");
  return table;
}

RbfRegression::Options RbfRegression::options_from(const ParameterValues& values) {
  return option_table().parse(values);
}

RbfRegression::RbfRegression(const ParameterValues& values) : RbfRegression(options_from(values)) {}

RbfRegression::RbfRegression(Options options) : options_(options) {
  const Options& o = options_;
  if (o.centres != Centres::All && o.n_centres < 1)
    fail("n_centres must be >= 1, found " + std::to_string(o.n_centres));
  if (!(o.width > 0)) fail("width must be > 0, found " + fmt(o.width));
  if (!(o.ridge > 0)) fail("ridge must be > 0, found " + fmt(o.ridge));
  if (!(o.validation_fraction > 0 && o.validation_fraction <= 0.9))
    fail("validation_fraction must be in (0, 0.9], found " + fmt(o.validation_fraction));
  if (o.max_evaluations < 1) fail("max_evaluations must be >= 1, found " + std::to_string(o.max_evaluations));
  if (o.kmeans_iterations < 1)
    fail("kmeans_iterations must be >= 1, found " + std::to_string(o.kmeans_iterations));
  if (!(o.grid_resolution > 0))
    fail("grid_resolution must be > 0, found " + fmt(o.grid_resolution));
  if (o.grid_max_nodes < 8) fail("grid_max_nodes must be >= 8, found " + std::to_string(o.grid_max_nodes));
}

RbfRegression::~RbfRegression() = default;

bool RbfRegression::uses_grid(Eigen::Index input_dim) const {
  return options_.evaluation == Evaluation::Grid ||
         (options_.evaluation == Evaluation::Auto && input_dim <= 2);
}

void RbfRegression::require_fitted(const char* what) const {
  if (!fitted()) fail(std::string(what) + " called before fit() or load()");
}

void RbfRegression::fit(const MatrixRef& X, const MatrixRef& Z) {
  const auto t0 = std::chrono::steady_clock::now();
  const Options& o = options_;
  const Eigen::Index n = X.rows(), d = X.cols();
  if (n != Z.rows())
    fail("fit: X has " + std::to_string(n) + " rows but Z has " + std::to_string(Z.rows()) +
         "; each input row needs one target row");
  if (n < kMinRows)
    fail("fit needs at least " + std::to_string(kMinRows) + " training rows, found " + std::to_string(n));
  if (d < 1 || Z.cols() < 1)
    fail("fit: X and Z need at least one column, found " + std::to_string(d) + " and " + std::to_string(Z.cols()));
  if (o.evaluation == Evaluation::Grid && d > RegularGrid::kMaxDim)
    fail("evaluation = grid supports input dimension <= 3, found " + std::to_string(d) +
         "; use evaluation = exact");
  require_finite(X, "fit: X");
  require_finite(Z, "fit: Z");
  const Eigen::Index n_val = o.tune ? std::max<Eigen::Index>(1, static_cast<Eigen::Index>(std::llround(o.validation_fraction * static_cast<double>(n)))) : 0;
  const Eigen::Index n_train = n - n_val;
  if (o.centres != Centres::All && o.n_centres > (o.tune ? n_train : n))
    fail("fit: n_centres = " + std::to_string(o.n_centres) + " exceeds the " + std::to_string(o.tune ? n_train : n) +
         " rows available for fitting; lower n_centres or use centres = all");
  if (n_train < 2) fail("fit: validation_fraction leaves " + std::to_string(n_train) + " training rows; need >= 2");

  const Eigen::RowVectorXd mean = X.colwise().mean();
  const Eigen::RowVectorXd sd =
      ((X.rowwise() - mean).array().square().colwise().sum() / static_cast<double>(n - 1)).sqrt();
  for (Eigen::Index k = 0; k < d; ++k)
    if (!(sd(k) > 0))
      fail("fit: input column " + std::to_string(k) + " is constant (" + fmt(X(0, k)) +
           "); standardisation needs spread in every input dimension (drop the column)");
  const RowMatrix U = (X.rowwise() - mean).array().rowwise() / sd.array();
  if (o.centres != Centres::KMeans) {
    // Twin rows give twin centres: a singular Gram matrix that only the ridge holds up.
    const auto [a, b] = first_identical_rows(X);
    if (a >= 0)
      fail("fit: input rows " + std::to_string(a) + " and " + std::to_string(b) +
           " are identical; with centres = all|random they would be twin centres (merge duplicates or "
           "use centres = kmeans)");
  }

  summary_ = FitSummary{};
  grid_.reset();
  Rng rng(o.seed);
  // Held-out split: a seeded permutation (own modulo draws, portable).
  std::vector<Eigen::Index> perm(static_cast<std::size_t>(n));
  std::iota(perm.begin(), perm.end(), Eigen::Index{0});
  for (std::size_t i = perm.size() - 1; i > 0; --i)
    std::swap(perm[i], perm[static_cast<std::size_t>(rng() % (i + 1))]);
  std::vector<Eigen::Index> train(perm.begin(), perm.begin() + n_train), val(perm.begin() + n_train, perm.end());
  std::sort(train.begin(), train.end());
  std::sort(val.begin(), val.end());

  const bool all = o.centres == Centres::All;
  RowMatrix C;
  if (o.centres == Centres::KMeans) {
    C = kmeans(U, o.n_centres, o.kmeans_iterations, rng, summary_.kmeans_iterations);
  } else if (o.centres == Centres::Random) {
    std::vector<Eigen::Index> pick(static_cast<std::size_t>(n));
    std::iota(pick.begin(), pick.end(), Eigen::Index{0});
    for (std::size_t i = 0; i < static_cast<std::size_t>(o.n_centres); ++i)
      std::swap(pick[i], pick[i + static_cast<std::size_t>(rng() % (pick.size() - i))]);
    pick.resize(static_cast<std::size_t>(o.n_centres));
    std::sort(pick.begin(), pick.end());
    C = rows_of(U, pick);
  }

  const Eigen::MatrixXd Zall = Z;
  double sigma = o.width, lambda = o.ridge;
  if (o.tune) {
    const RowMatrix U_tr = rows_of(U, train), U_va = rows_of(U, val);
    Eigen::MatrixXd Z_tr(n_train, Z.cols()), Z_va(n_val, Z.cols());
    for (Eigen::Index i = 0; i < n_train; ++i) Z_tr.row(i) = Zall.row(train[static_cast<std::size_t>(i)]);
    for (Eigen::Index i = 0; i < n_val; ++i) Z_va.row(i) = Zall.row(val[static_cast<std::size_t>(i)]);
    const Eigen::RowVectorXd m_tr = Z_tr.colwise().mean();
    const Eigen::MatrixXd Zc_tr = Z_tr.rowwise() - m_tr;
    // A failed solve scores far worse than predicting the mean, so BOBYQA backs off.
    const double penalty = 1e3 * ((Z_va.rowwise() - m_tr).rowwise().squaredNorm().mean() + 1.0);
    const RowMatrix& centres_tr = all ? U_tr : C;
    const double sigma0 = mean_nearest_distance(centres_tr);
    summary_.start_width = sigma0;
    struct Context {
      const RowMatrix *U_tr, *U_va, *centres;
      const Eigen::MatrixXd *Zc_tr, *Z_va;
      const Eigen::RowVectorXd* m_tr;
      bool all;
      double penalty;
      int evaluations;
    } ctx{&U_tr, &U_va, &centres_tr, &Zc_tr, &Z_va, &m_tr, all, penalty, 0};
    auto objective = [](const std::vector<double>& theta, std::vector<double>&, void* data) {
      auto* c = static_cast<Context*>(data);
      ++c->evaluations;
      const double s = std::exp(theta[0]), l = std::exp(theta[1]);
      Eigen::MatrixXd W;
      if (!solve_weights(*c->U_tr, *c->centres, *c->Zc_tr, s, l, c->all, W)) return c->penalty;
      Eigen::MatrixXd pred = features(*c->U_va, *c->centres, s) * W;
      pred.rowwise() += *c->m_tr;
      const double err = (pred - *c->Z_va).rowwise().squaredNorm().mean();
      return std::isfinite(err) ? err : c->penalty;
    };
    if (!(sigma0 > 0)) fail("fit: the centres coincide (zero spacing); cannot choose a starting width");
    nlopt::opt opt(nlopt::LN_BOBYQA, 2);
    std::vector<double> theta{std::log(sigma0), std::log(1e-3)};
    opt.set_lower_bounds({theta[0] - std::log(100.0), std::log(1e-10)});
    opt.set_upper_bounds({theta[0] + std::log(100.0), std::log(1e2)});
    opt.set_initial_step({0.5, 2.0});
    opt.set_xtol_abs(1e-3);
    opt.set_ftol_rel(1e-9);
    opt.set_maxeval(static_cast<int>(o.max_evaluations));
    opt.set_min_objective(objective, &ctx);
    double best = 0;
    nlopt::result result;
    try {
      result = opt.optimize(theta, best);
    } catch (const std::exception& e) {
      fail(std::string("NLopt LN_BOBYQA failed while minimising the held-out error: ") + e.what());
    }
    sigma = std::exp(theta[0]);
    lambda = std::exp(theta[1]);
    summary_.validation_error = best;
    summary_.evaluations = ctx.evaluations;
    summary_.nlopt_result = static_cast<int>(result);
  }

  // Final weights on every row.
  const Eigen::RowVectorXd z_mean = Zall.colwise().mean();
  const Eigen::MatrixXd Zc = Zall.rowwise() - z_mean;
  if (all) C = U;
  Eigen::MatrixXd W;
  if (!solve_weights(U, C, Zc, sigma, lambda, all, W))
    fail("fit: the ridge system is not positive definite at width " + fmt(sigma) + ", ridge " + fmt(lambda) +
         "; raise ridge or lower width");
  mean_ = mean;
  sd_ = sd;
  C_ = std::move(C);
  W_ = std::move(W);
  z_mean_ = z_mean;
  sigma_ = sigma;
  lambda_ = lambda;
  summary_.width = sigma;
  summary_.ridge = lambda;
  summary_.centres = C_.rows();
  if (uses_grid(d)) build_grid();
  summary_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void RbfRegression::predict_exact(const MatrixRef& Xq, Eigen::Ref<Eigen::MatrixXd> out) const {
  for (Eigen::Index b0 = 0; b0 < Xq.rows(); b0 += kBlock) {
    const Eigen::Index b = std::min(kBlock, Xq.rows() - b0);
    const RowMatrix U = (Xq.middleRows(b0, b).rowwise() - mean_).array().rowwise() / sd_.array();
    out.middleRows(b0, b).noalias() = features(U, C_, sigma_) * W_;
    out.middleRows(b0, b).rowwise() += z_mean_;
  }
}

void RbfRegression::build_grid() {
  grid_.reset();
  // Box: the centres' extent (in input units) padded by 3 sigma, beyond which every
  // basis function is below exp(-4.5) and f is close to z_mean.
  const Eigen::Index d = mean_.size();
  const double scale = C_.rows() > 1 ? std::min(sigma_, mean_nearest_distance(C_)) : sigma_;
  Eigen::VectorXd lo(d), hi(d), spacing(d);
  for (Eigen::Index k = 0; k < d; ++k) {
    const double pad = 3.0 * sigma_ * sd_(k);
    lo(k) = mean_(k) + sd_(k) * C_.col(k).minCoeff() - pad;
    hi(k) = mean_(k) + sd_(k) * C_.col(k).maxCoeff() + pad;
    spacing(k) = scale * sd_(k) / options_.grid_resolution;
  }
  auto g = std::make_unique<Grid>();
  g->grid = RegularGrid::covering(lo, hi, spacing, options_.grid_max_nodes, W_.cols(), kName);
  const Eigen::MatrixXd P = g->grid.node_positions();
  Eigen::MatrixXd F(P.rows(), W_.cols());
  predict_exact(P, F);
  auto& values = g->grid.values();
  for (Eigen::Index i = 0; i < F.rows(); ++i)
    for (Eigen::Index c = 0; c < F.cols(); ++c)
      values[static_cast<std::size_t>(i * F.cols() + c)] = static_cast<float>(F(i, c));
  summary_.grid_nodes = g->grid.node_count();
  grid_ = std::move(g);
}

void RbfRegression::predict(const MatrixRef& Xq, Eigen::Ref<Eigen::MatrixXd> out) const {
  require_fitted("predict");
  if (Xq.cols() != mean_.size())
    fail("predict: queries have " + std::to_string(Xq.cols()) + " columns, the model was fitted on " +
         std::to_string(mean_.size()));
  if (out.rows() != Xq.rows() || out.cols() != W_.cols())
    fail("predict: output is " + std::to_string(out.rows()) + " x " + std::to_string(out.cols()) +
         ", expected " + std::to_string(Xq.rows()) + " x " + std::to_string(W_.cols()));
  require_finite(Xq, "predict: queries");
  if (Xq.rows() == 0) return;
  if (!grid_) {
    predict_exact(Xq, out);
    return;
  }
  const RegularGrid& g = grid_->grid;
  std::vector<Eigen::Index> outside;
  std::vector<double> acc(static_cast<std::size_t>(g.width()));
  std::array<double, RegularGrid::kMaxDim> q{};
  RegularGrid::Cell cell;
  for (Eigen::Index i = 0; i < Xq.rows(); ++i) {
    for (Eigen::Index k = 0; k < Xq.cols(); ++k) q[static_cast<std::size_t>(k)] = Xq(i, k);
    if (!g.locate(q.data(), cell)) {
      outside.push_back(i);
      continue;
    }
    g.interpolate(cell, acc.data());
    for (Eigen::Index c = 0; c < W_.cols(); ++c) out(i, c) = acc[static_cast<std::size_t>(c)];
  }
  if (outside.empty()) return;
  Eigen::MatrixXd Xo(static_cast<Eigen::Index>(outside.size()), Xq.cols()), Fo(Xo.rows(), W_.cols());
  for (std::size_t j = 0; j < outside.size(); ++j) Xo.row(static_cast<Eigen::Index>(j)) = Xq.row(outside[j]);
  predict_exact(Xo, Fo);
  for (std::size_t j = 0; j < outside.size(); ++j) out.row(outside[j]) = Fo.row(static_cast<Eigen::Index>(j));
}

void RbfRegression::save(StateArchive& archive) const {
  require_fitted("save");
  archive.plugin = kName;
  archive.state_version = kStateVersion;
  archive.put("input_mean", Eigen::MatrixXd(mean_));
  archive.put("input_sd", Eigen::MatrixXd(sd_));
  archive.put("centres", Eigen::MatrixXd(C_));
  archive.put("weights", W_);
  archive.put("target_mean", Eigen::MatrixXd(z_mean_));
  archive.put("width", sigma_);
  archive.put("ridge", lambda_);
  archive.put("validation_error", summary_.validation_error);
}

void RbfRegression::load(const StateArchive& archive) {
  archive.require_version(kName, kStateVersion);
  const Eigen::MatrixXd& mean = archive.get_matrix("input_mean");
  const Eigen::MatrixXd& sd = archive.get_matrix("input_sd");
  const Eigen::MatrixXd& C = archive.get_matrix("centres");
  const Eigen::MatrixXd& W = archive.get_matrix("weights");
  const Eigen::MatrixXd& zm = archive.get_matrix("target_mean");
  const double sigma = archive.get_real("width"), lambda = archive.get_real("ridge");
  const Eigen::Index d = mean.cols();
  if (mean.rows() != 1 || sd.rows() != 1 || sd.cols() != d || d < 1 || C.cols() != d || C.rows() < 1 ||
      W.rows() != C.rows() || W.cols() < 1 || zm.rows() != 1 || zm.cols() != W.cols())
    fail("load: inconsistent shapes: input_mean " + std::to_string(mean.rows()) + "x" + std::to_string(d) +
         ", centres " + std::to_string(C.rows()) + "x" + std::to_string(C.cols()) + ", weights " +
         std::to_string(W.rows()) + "x" + std::to_string(W.cols()) + "; expected 1xd, Mxd, Mxd_out");
  if (!(sigma > 0) || !(lambda > 0) || !(sd.array() > 0).all())
    fail("load: width, ridge and input_sd must be positive");
  if (options_.evaluation == Evaluation::Grid && d > RegularGrid::kMaxDim)
    fail("load: evaluation = grid supports input dimension <= 3, the archive has " + std::to_string(d));
  mean_ = mean.row(0);
  sd_ = sd.row(0);
  C_ = C;
  W_ = W;
  z_mean_ = zm.row(0);
  sigma_ = sigma;
  lambda_ = lambda;
  summary_ = FitSummary{};
  summary_.width = sigma;
  summary_.ridge = lambda;
  summary_.centres = C_.rows();
  if (archive.has("validation_error")) summary_.validation_error = archive.get_real("validation_error");
  grid_.reset();
  if (uses_grid(d)) build_grid();
}

}  // namespace manitrack::plugins
