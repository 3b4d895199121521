#include "nadaraya_watson/nadaraya_watson.hpp"
#include "manitrack/sdk/checks.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <nanoflann.hpp>
#include <nlopt.hpp>

#include "manitrack/plugins/common/regular_grid.hpp"
#include "manitrack/sdk/checks.hpp"
#include "manitrack/sdk/error.hpp"
#include "manitrack/sdk/memory.hpp"

namespace manitrack::plugins {
namespace {

using RowMatrix = NadarayaWatson::RowMatrix;

// Queries per block of the dense (exact) evaluation: the block's distance matrix
// (block x N doubles) stays a few MB for N in the tens of thousands.
constexpr Eigen::Index kExactBlock = 32;
constexpr Eigen::Index kMinRows = 3;
// Rows per kd-tree leaf. With 12-D inputs and a 4h radius the search visits many leaves;
// larger leaves (contiguous rows, see Index) cost fewer node visits than they add distances.
constexpr std::size_t kLeafSize = 32;
// Largest group label fit_grouped() accepts (labels index a dense weight vector).
constexpr int kMaxGroups = 1 << 20;
// evaluation = auto uses the grid only when it resolves h with at least this many nodes.
constexpr double kAutoMinNodesPerBandwidth = 1.0;

[[noreturn]] void fail(const std::string& message) {
  throw Error(std::string(NadarayaWatson::kName) + ": " + message);
}

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

template <class T>
using RowMatrixOf = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// nanoflann dataset adaptor over the rows of a row-major matrix.
template <class T>
struct RowsAdaptor {
  const RowMatrixOf<T>& points;
  std::size_t kdtree_get_point_count() const { return static_cast<std::size_t>(points.rows()); }
  T kdtree_get_pt(std::size_t i, std::size_t d) const {
    return points(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d));
  }
  template <class Box>
  bool kdtree_get_bbox(Box&) const { return false; }
};

// T = double for the LOO sums (bandwidth selection), float for predictions: half the memory
// per row, which the 12-D sensor readouts' searches are bound by; the kernel sums themselves
// accumulate in double (a float distance moves a weight by ~1e-6 of itself).
template <class T>
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<T, RowsAdaptor<T>, T>,
                                                   RowsAdaptor<T>, -1, std::uint32_t>;

// Training rows [first, last] left out of a kernel sum: row j alone for classic LOO,
// rows j-w..j+w for the windowed LOO (time series: adjacent frames are near copies).
struct Skip {
  std::int64_t first = 1, last = 0;  // empty by default
  bool contains(std::uint32_t i) const {
    return static_cast<std::int64_t>(i) >= first && static_cast<std::int64_t>(i) <= last;
  }
  std::int64_t size() const { return last >= first ? last - first + 1 : 0; }
};

Skip skip_window(Eigen::Index row, std::int64_t window, Eigen::Index n) {
  return {std::max<std::int64_t>(0, row - window), std::min<std::int64_t>(n - 1, row + window)};
}

// nanoflann result set that accumulates the kernel sums directly during the radius
// search (no neighbour list, no sort): den += w, num += w z_i with
// w = exp(-(|u|^2 - shift)/2) (shift = 0 near the data; the nearest distance far away).
template <class T>
struct KernelAccumulator {
  T radius2;
  const T* Z;            // row-major targets
  Eigen::Index d_out;
  Skip skip;             // training rows left out (LOO)
  double* num;           // d_out
  const int* group = nullptr;         // predict_grouped: group of each row ...
  const double* group_weight = nullptr;  // ... and the weight of each group
  double shift = 0.0;
  double den = 0.0;
  std::size_t count = 0;

  std::size_t size() const { return count; }
  bool full() const { return true; }
  T worstDist() const { return radius2; }
  bool addPoint(T dist2, std::uint32_t i) {
    if (dist2 >= radius2 || skip.contains(i)) return true;
    double w = std::exp(-0.5 * (static_cast<double>(dist2) - shift));
    if (group) w *= group_weight[group[i]];
    den += w;
    const T* z = Z + static_cast<Eigen::Index>(i) * d_out;
    for (Eigen::Index c = 0; c < d_out; ++c) num[c] += w * z[c];
    ++count;
    return true;
  }
};

// kd-tree over the training inputs divided by h (so the kernel is isotropic there), in
// training order: the LOO sums' skip windows are row ranges.
struct LooIndex {
  RowMatrix scaled;
  RowsAdaptor<double> adaptor;
  KdTree<double> tree;
  LooIndex(const RowMatrix& X, const Eigen::VectorXd& h)
      : scaled(X * h.cwiseInverse().asDiagonal()),
        adaptor{scaled},
        tree(static_cast<int>(X.cols()), adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize)) {}
};

}  // namespace

// The prediction index: X / h in float (see KdTree), with its rows, targets and groups stored
// in the tree's leaf order, so a leaf's rows are contiguous in memory (the sums do not depend
// on the order). For d >= 3 inputs X / h is first rotated onto its principal axes about its
// mean: distances are unchanged, and the tree's first splits fall along the directions of
// largest spread, so a search visits fewer leaves (12-D sensor inputs spread over a few
// dominant directions).
struct NadarayaWatson::Index {
  using FloatRows = RowMatrixOf<float>;
  Eigen::RowVectorXd center;  // d >= 3: mean of X / h ...
  Eigen::MatrixXd rotation;   // ... and its principal axes (d x d; else empty); set by rotated(),
                              // so declared (constructed) before `scaled`
  FloatRows scaled;           // rotated X / h, leaf order
  FloatRows targets;          // Z, same order
  std::vector<int> groups;    // grouped fit: the groups, same order (else empty)
  std::vector<std::uint32_t> fit_row;  // the row of fit's X at each leaf-order row
  RowsAdaptor<float> adaptor;
  KdTree<float> tree;
  Index(const RowMatrix& X, const Eigen::VectorXd& h, const RowMatrix& Z, const std::vector<int>& g)
      : scaled(rotated(X * h.cwiseInverse().asDiagonal(), center, rotation)),
        adaptor{scaled},
        tree(static_cast<int>(X.cols()), adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize)) {
    const std::vector<std::uint32_t> order(tree.vAcc.begin(), tree.vAcc.end());
    fit_row = order;
    FloatRows s(scaled.rows(), scaled.cols());
    targets.resize(Z.rows(), Z.cols());
    if (!g.empty()) groups.resize(g.size());
    for (std::size_t k = 0; k < order.size(); ++k) {
      const auto i = static_cast<Eigen::Index>(order[k]), r = static_cast<Eigen::Index>(k);
      s.row(r) = scaled.row(i);
      targets.row(r) = Z.row(i).cast<float>();
      if (!g.empty()) groups[k] = g[order[k]];
    }
    scaled.swap(s);
    tree.buildIndex();  // same leaves, now over contiguous rows
  }
  static FloatRows rotated(const RowMatrix& u, Eigen::RowVectorXd& center, Eigen::MatrixXd& rotation) {
    if (u.cols() < 3) return u.cast<float>();
    center = u.colwise().mean();
    const RowMatrix centred = u.rowwise() - center;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(centred.transpose() * centred);
    rotation = eig.eigenvectors().rowwise().reverse();  // largest spread first
    return (centred * rotation).cast<float>();
  }
  // A query x / h in the tree's coordinates.
  void query(const Eigen::VectorXd& u, Eigen::VectorXf& out) const {
    if (rotation.size()) out = (rotation.transpose() * (u - center.transpose())).cast<float>();
    else out = u.cast<float>();
  }
};

// Numerator (columns 1..d_out) and denominator (column 0) of f on a regular grid.
struct NadarayaWatson::Grid {
  RegularGrid grid;
};

const OptionTable<NadarayaWatson::Options>& NadarayaWatson::option_table() {
  static const OptionTable<Options> table =
      OptionTable<Options>(kName)
          .choice("bandwidth_mode", &Options::bandwidth_mode,
                  {{"per_dim", BandwidthMode::PerDim}, {"scalar", BandwidthMode::Scalar}},
                  "per_dim: one kernel std per input dimension (inputs in different units); scalar: one "
                  "for all (inputs already commensurate, fewer parameters to tune)")
          .choice("bandwidth_rule", &Options::bandwidth_rule,
                  {{"loo", BandwidthRule::Loo},
                   {"scott", BandwidthRule::Scott},
                   {"silverman", BandwidthRule::Silverman},
                   {"fixed", BandwidthRule::Fixed}},
                  "loo: NLopt LN_BOBYQA minimising leave-one-out squared error; scott/silverman: rules of "
                  "thumb (fast, smoother); fixed: use `bandwidth`")
          .real("bandwidth", &Options::bandwidth,
                "kernel std in input units, every dimension, used only when bandwidth_rule = fixed", "(0, )")
          .real("bandwidth_scale", &Options::bandwidth_scale,
                "multiplies the selected bandwidth; > 1 gives a smoother map than LOO (whose bandwidths "
                "come out small, almost a lookup) when the tracker needs smoothness",
                "(0, )")
          .integer("loo_max_points", &Options::loo_max_points,
                   "rows at which the LOO error is evaluated (seeded random subset); 0 = all rows (O(N) "
                   "per evaluation times neighbours)")
          .integer("loo_exclude_window", &Options::loo_exclude_window,
                   "LOO leaves out rows j-w..j+w, not just j: set to a few frames for time series, where "
                   "adjacent frames are near copies and classic LOO (0, statsmodels') drives h to a lookup",
                   "[0, )")
          .integer("loo_max_evaluations", &Options::loo_max_evaluations,
                   "NLopt stop: at most this many LOO evaluations (BOBYQA needs 2n+1 to start)",
                   "[1, 2147483647]")  // NLopt's maxeval is an int
          .choice("evaluation", &Options::evaluation,
                  {{"auto", Evaluation::Auto},
                   {"exact", Evaluation::Exact},
                   {"truncated", Evaluation::Truncated},
                   {"grid", Evaluation::Grid}},
                  "auto: grid for input dim <= 2 (latent spaces), else truncated; exact: dense sums "
                  "(reference, slow); truncated: kd-tree, kernels cut at truncation_radius; grid: "
                  "interpolated table, input dim <= 3 (fastest)")
          .real("truncation_radius", &Options::truncation_radius,
                "kernel cut-off in units of h (truncated/grid and the LOO sums): dropped weight per row "
                "< exp(-r^2/2); raise for accuracy, lower for speed",
                "(0, )")
          .real("grid_nodes_per_bandwidth", &Options::grid_nodes_per_bandwidth,
                "grid nodes per kernel std (evaluation = grid): bilinear error falls with its square", "(0, )")
          .integer("grid_max_nodes", &Options::grid_max_nodes,
                   "cap on grid nodes (memory = nodes * (outputs + 1) * 4 bytes); the spacing grows when the "
                   "cap binds",
                   "[8, )")
          .integer("seed", &Options::seed, "seed of the LOO evaluation subset", "[0, )");
  return table;
}

NadarayaWatson::Options NadarayaWatson::options_from(const ParameterValues& values) {
  return option_table().parse(values);
}

NadarayaWatson::NadarayaWatson(const ParameterValues& values) : NadarayaWatson(options_from(values)) {}

NadarayaWatson::NadarayaWatson(Options options) : options_(options) {
  const Options& o = options_;
  if (!(o.bandwidth > 0)) fail("bandwidth must be > 0, found " + fmt(o.bandwidth));
  if (!(o.bandwidth_scale > 0)) fail("bandwidth_scale must be > 0, found " + fmt(o.bandwidth_scale));
  if (!(o.truncation_radius > 0))
    fail("truncation_radius must be > 0 (in units of h), found " + fmt(o.truncation_radius));
  if (o.loo_max_points < 0 || o.loo_max_points == 1 || o.loo_max_points == 2)
    fail("loo_max_points must be 0 (all rows) or >= 3, found " + std::to_string(o.loo_max_points));
  if (o.loo_exclude_window < 0)
    fail("loo_exclude_window must be >= 0 (rows), found " + std::to_string(o.loo_exclude_window));
  if (o.loo_max_evaluations < 1)
    fail("loo_max_evaluations must be >= 1, found " + std::to_string(o.loo_max_evaluations));
  if (!(o.grid_nodes_per_bandwidth > 0))
    fail("grid_nodes_per_bandwidth must be > 0, found " + fmt(o.grid_nodes_per_bandwidth));
  if (o.grid_max_nodes < 8)
    fail("grid_max_nodes must be >= 8, found " + std::to_string(o.grid_max_nodes));
}

NadarayaWatson::~NadarayaWatson() = default;

NadarayaWatson::Evaluation NadarayaWatson::evaluation_for(Eigen::Index input_dim) const {
  if (options_.evaluation != Evaluation::Auto) return options_.evaluation;
  return input_dim <= 2 ? Evaluation::Grid : Evaluation::Truncated;
}

void NadarayaWatson::require_fitted(const char* what) const {
  if (!fitted()) fail(std::string(what) + " called before fit() or load()");
}

// ---------------------------------------------------------------------------------
// Kernel sums

namespace {

// Truncated kernel sum at one scaled query u (= x / h) with rows `skip` left out. Writes
// f(u) into out (d_out). Rows beyond the radius r are dropped. With none inside, the
// weights are shifted by the nearest squared distance d_min^2 and the ball grows to
// d^2 < d_min^2 + r^2: the same relative cut-off (a weight below exp(-r^2/2) of the
// largest), so far from the data the result is the exact sum's (nearest-dominated)
// value even where the data pile up in near-duplicate clusters.
// group/group_weight (both or neither): predict_grouped's weights.
template <class T>
void truncated_row(const KdTree<T>& tree, const RowMatrixOf<T>& Z, double radius2, const T* u,
                   Skip skip, double* out, const int* group = nullptr, const double* group_weight = nullptr) {
  const Eigen::Index d_out = Z.cols();
  std::fill(out, out + d_out, 0.0);
  const nanoflann::SearchParams unsorted(32, 0.0f, false);
  KernelAccumulator<T> acc{static_cast<T>(radius2), Z.data(), d_out, skip, out, group, group_weight};
  tree.findNeighbors(acc, u, unsorted);
  if (acc.count == 0) {
    // Among the size()+1 nearest rows at least one is not left out.
    const std::size_t k = static_cast<std::size_t>(skip.size()) + 1;
    std::vector<std::uint32_t> idx(k);
    std::vector<T> dist2(k);
    const std::size_t found = tree.knnSearch(u, k, idx.data(), dist2.data());
    T dmin2 = std::numeric_limits<T>::infinity();
    for (std::size_t j = 0; j < found; ++j)
      if (!skip.contains(idx[j])) dmin2 = std::min(dmin2, dist2[j]);
    // nextafter: the nearest row itself must pass the strict `dist2 < radius2` test.
    KernelAccumulator<T> far{std::nextafter(static_cast<T>(dmin2 + radius2), std::numeric_limits<T>::infinity()),
                             Z.data(), d_out, skip, out, group, group_weight};
    far.shift = dmin2;
    tree.findNeighbors(far, u, unsorted);
    acc = far;
  }
  const double inv = 1.0 / acc.den;
  for (Eigen::Index c = 0; c < d_out; ++c) out[c] *= inv;
}

// Dense kernel sums for the scaled queries U (m x d) against the scaled training inputs
// (given transposed, d x N, so each dimension is contiguous). skip (if given) lists, per
// query, the training rows left out of its sum; row_weight (if given, N) multiplies each
// training row's kernel (predict_grouped). Writes m x d_out into out.
void exact_rows(const RowMatrix& XsT, const RowMatrix& Z, const RowMatrix& U,
                const std::vector<Skip>* skip, Eigen::Ref<Eigen::MatrixXd> out,
                const Eigen::RowVectorXd* row_weight = nullptr) {
  const Eigen::Index n = XsT.cols(), d = XsT.rows(), m = U.rows();
  RowMatrix D2(std::min(kExactBlock, m), n);
  for (Eigen::Index b0 = 0; b0 < m; b0 += kExactBlock) {
    const Eigen::Index b = std::min(kExactBlock, m - b0);
    for (Eigen::Index q = 0; q < b; ++q) {
      auto row = D2.row(q).array();
      row.setZero();
      for (Eigen::Index k = 0; k < d; ++k) row += (XsT.row(k).array() - U(b0 + q, k)).square();
      if (skip) {
        const Skip& sk = (*skip)[static_cast<std::size_t>(b0 + q)];
        for (std::int64_t c = sk.first; c <= sk.last; ++c) row(c) = std::numeric_limits<double>::infinity();
      }
      // Shift by the smallest distance so the largest weight is 1: no underflow to 0/0
      // far from the data, and the ratio is unchanged.
      const double dmin = row.minCoeff();
      row = (-0.5 * (row - dmin)).exp();
      if (row_weight) row *= row_weight->array();
    }
    auto W = D2.topRows(b);
    const Eigen::VectorXd den = W.rowwise().sum();
    out.middleRows(b0, b).noalias() = W * Z;
    out.middleRows(b0, b).array().colwise() /= den.array();
  }
}

}  // namespace

double NadarayaWatson::loo_error(const Eigen::VectorXd& h, const std::vector<Eigen::Index>& rows,
                                 bool truncated) const {
  require_fitted("loo_error");
  if (h.size() != X_.cols()) fail("loo_error: bandwidth has " + std::to_string(h.size()) +
                                  " entries, expected " + std::to_string(X_.cols()));
  const Eigen::Index d_out = Z_.cols(), n = X_.rows();
  const std::int64_t window = options_.loo_exclude_window;
  double total = 0.0;
  if (truncated) {
    const LooIndex index(X_, h);
    const double radius2 = options_.truncation_radius * options_.truncation_radius;
    Eigen::VectorXd pred(d_out);
    for (const Eigen::Index j : rows) {
      truncated_row(index.tree, Z_, radius2, index.scaled.row(j).data(), skip_window(j, window, n), pred.data());
      total += (Z_.row(j).transpose() - pred).squaredNorm();
    }
  } else {
    const RowMatrix XsT = (X_ * h.cwiseInverse().asDiagonal()).transpose();
    RowMatrix U(static_cast<Eigen::Index>(rows.size()), X_.cols());
    std::vector<Skip> skip(rows.size());
    for (std::size_t q = 0; q < rows.size(); ++q) {
      U.row(static_cast<Eigen::Index>(q)) = X_.row(rows[q]).cwiseQuotient(h.transpose());
      skip[q] = skip_window(rows[q], window, n);
    }
    Eigen::MatrixXd pred(U.rows(), d_out);
    exact_rows(XsT, Z_, U, &skip, pred);
    for (std::size_t q = 0; q < rows.size(); ++q)
      total += (Z_.row(rows[q]) - pred.row(static_cast<Eigen::Index>(q))).squaredNorm();
  }
  return total / static_cast<double>(rows.size());
}

// ---------------------------------------------------------------------------------
// Fit

Eigen::VectorXd NadarayaWatson::select_bandwidth() {
  const Eigen::Index n = X_.rows(), d = X_.cols();
  const Eigen::RowVectorXd mean = X_.colwise().mean();
  Eigen::VectorXd sigma = ((X_.rowwise() - mean).array().square().colwise().sum() /
                           static_cast<double>(n - 1)).sqrt().transpose();
  const bool scalar = options_.bandwidth_mode == BandwidthMode::Scalar;
  if (scalar) sigma.setConstant(std::sqrt(sigma.array().square().mean()));
  const double dd = static_cast<double>(d);
  const double scott = std::pow(static_cast<double>(n), -1.0 / (dd + 4.0));
  const Eigen::VectorXd h_scott = sigma * scott;

  summary_.start_bandwidth = h_scott;
  switch (options_.bandwidth_rule) {
    case BandwidthRule::Fixed:
      summary_.rule = "fixed";
      return Eigen::VectorXd::Constant(d, options_.bandwidth);
    case BandwidthRule::Scott: summary_.rule = "scott"; return h_scott;
    case BandwidthRule::Silverman:
      summary_.rule = "silverman";
      return h_scott * std::pow(4.0 / (dd + 2.0), 1.0 / (dd + 4.0));
    case BandwidthRule::Loo: break;
  }
  summary_.rule = "loo";

  // Evaluation rows: all, or a seeded subset (partial Fisher-Yates with our own modulo
  // draw so the subset does not depend on the standard library's distributions).
  std::vector<Eigen::Index> rows(static_cast<std::size_t>(n));
  std::iota(rows.begin(), rows.end(), Eigen::Index{0});
  if (options_.loo_max_points > 0 && options_.loo_max_points < n) {
    Rng rng(options_.seed);
    const auto m = static_cast<std::size_t>(options_.loo_max_points);
    for (std::size_t i = 0; i < m; ++i) {
      const std::size_t j = i + static_cast<std::size_t>(rng() % (rows.size() - i));
      std::swap(rows[i], rows[j]);
    }
    rows.resize(m);
    std::sort(rows.begin(), rows.end());
  }
  summary_.loo_points = static_cast<std::int64_t>(rows.size());
  const bool truncated = evaluation_for(d) != Evaluation::Exact;

  // Optimise over theta = log h: positivity for free and a scale-free step; BOBYQA
  // builds a quadratic model, which suits the smooth CV curve. Bounds: log h_scott
  // - log 1000 .. + log 10 per dimension.
  //  stage 1: one common factor on Scott's vector (the only stage in scalar mode);
  //  stage 2 (per_dim with d >= 2): every log h_d, started from stage 1's result — far
  //           fewer evaluations than starting the d-dimensional search at Scott's.
  // Both share the loo_max_evaluations budget.
  const Eigen::ArrayXd log_scott = h_scott.array().log();
  const double lo_factor = -std::log(1000.0), hi_factor = std::log(10.0);
  struct Context {
    const NadarayaWatson* self;
    const std::vector<Eigen::Index>* rows;
    bool truncated;
    const Eigen::ArrayXd* log_scott;
    int evaluations;
  } ctx{this, &rows, truncated, &log_scott, 0};
  // theta of size 1: the common log factor; of size d: log h itself.
  auto to_h = [&log_scott](const std::vector<double>& theta) -> Eigen::VectorXd {
    if (theta.size() == 1) return (log_scott + theta[0]).exp().matrix();
    return Eigen::Map<const Eigen::VectorXd>(theta.data(), static_cast<Eigen::Index>(theta.size())).array().exp().matrix();
  };
  auto objective = [](const std::vector<double>& theta, std::vector<double>&, void* data) {
    auto* c = static_cast<Context*>(data);
    ++c->evaluations;
    Eigen::VectorXd h;
    if (theta.size() == 1) h = (*c->log_scott + theta[0]).exp().matrix();
    else h = Eigen::Map<const Eigen::VectorXd>(theta.data(), static_cast<Eigen::Index>(theta.size())).array().exp().matrix();
    return c->self->loo_error(h, *c->rows, c->truncated);
  };
  auto run = [&](std::vector<double>& theta, const std::vector<double>& lower, const std::vector<double>& upper,
                 int max_evaluations, double& best) {
    nlopt::opt opt(nlopt::LN_BOBYQA, static_cast<unsigned>(theta.size()));
    opt.set_lower_bounds(lower);
    opt.set_upper_bounds(upper);
    opt.set_initial_step(std::vector<double>(theta.size(), 0.5));
    opt.set_xtol_abs(1e-3);
    opt.set_ftol_rel(1e-9);
    opt.set_maxeval(max_evaluations);
    opt.set_min_objective(objective, &ctx);
    try {
      return opt.optimize(theta, best);
    } catch (const std::exception& e) {
      fail(std::string("NLopt LN_BOBYQA failed while minimising the LOO error: ") + e.what());
    }
  };
  const int budget = static_cast<int>(options_.loo_max_evaluations);
  double best = 0.0;
  std::vector<double> factor{0.0};
  nlopt::result result = run(factor, {lo_factor}, {hi_factor}, budget, best);
  std::vector<double> theta = factor;
  std::vector<double> lower{lo_factor}, upper{hi_factor};
  if (!scalar && d >= 2 && ctx.evaluations < budget) {
    theta.resize(static_cast<std::size_t>(d));
    lower.resize(theta.size());
    upper.resize(theta.size());
    for (Eigen::Index k = 0; k < d; ++k) {
      const auto i = static_cast<std::size_t>(k);
      lower[i] = log_scott(k) + lo_factor;
      upper[i] = log_scott(k) + hi_factor;
      // Start strictly inside the box: BOBYQA needs room for its initial simplex.
      theta[i] = std::clamp(log_scott(k) + factor[0], lower[i] + 0.5, upper[i] - 0.5);
    }
    result = run(theta, lower, upper, budget - ctx.evaluations, best);
  }
  summary_.loo_error = best;
  for (std::size_t k = 0; k < theta.size(); ++k)
    if (theta[k] <= lower[k] + 1e-6) summary_.loo_at_lower_bound = true;
  summary_.evaluations = ctx.evaluations;
  summary_.nlopt_result = static_cast<int>(result);
  return to_h(theta);
}

void NadarayaWatson::fit(const MatrixRef& X, const MatrixRef& Z) { fit_impl(X, Z, {}); }

void NadarayaWatson::fit_grouped(const MatrixRef& X, const MatrixRef& Z, const std::vector<int>& groups) {
  if (static_cast<Eigen::Index>(groups.size()) != X.rows())
    fail("fit_grouped: " + std::to_string(groups.size()) + " group labels for " + std::to_string(X.rows()) +
         " rows; each row needs one");
  for (std::size_t i = 0; i < groups.size(); ++i)
    if (groups[i] < 0 || groups[i] >= kMaxGroups)
      fail("fit_grouped: group label of row " + std::to_string(i) + " is " + std::to_string(groups[i]) +
           ", expected 0 <= label < " + std::to_string(kMaxGroups));
  fit_impl(X, Z, groups);
}

void NadarayaWatson::fit_impl(const MatrixRef& X, const MatrixRef& Z, const std::vector<int>& groups) {
  const auto t0 = std::chrono::steady_clock::now();
  if (X.rows() != Z.rows())
    fail("fit: X has " + std::to_string(X.rows()) + " rows but Z has " + std::to_string(Z.rows()) +
         "; each input row needs one target row");
  if (X.rows() < kMinRows)
    fail("fit needs at least " + std::to_string(kMinRows) + " training rows, found " +
         std::to_string(X.rows()));
  if (X.cols() < 1 || Z.cols() < 1)
    fail("fit: X and Z need at least one column, found " + std::to_string(X.cols()) + " and " +
         std::to_string(Z.cols()));
  if (options_.evaluation == Evaluation::Grid && X.cols() > 3)
    fail("evaluation = grid supports input dimension <= 3, found " + std::to_string(X.cols()) +
         "; use evaluation = truncated");
  require_finite(X, kName, "fit: X");
  require_finite(Z, kName, "fit: Z");
  if (options_.bandwidth_rule != BandwidthRule::Fixed) {
    for (Eigen::Index k = 0; k < X.cols(); ++k)
      if (X.col(k).maxCoeff() == X.col(k).minCoeff())
        fail("fit: input column " + std::to_string(k) + " is constant (" + fmt(X(0, k)) +
             "); a data-driven bandwidth needs spread in every input dimension (drop the column "
             "or use bandwidth_rule = fixed)");
  }
  if (options_.bandwidth_rule == BandwidthRule::Loo && 2 * options_.loo_exclude_window + 2 > X.rows())
    fail("fit: loo_exclude_window = " + std::to_string(options_.loo_exclude_window) + " leaves no row for some of the " +
         std::to_string(X.rows()) + " LOO sums; need 2 w + 2 <= rows");
  if (options_.bandwidth_rule == BandwidthRule::Loo) {
    // Identical inputs make leave-one-out see the twin and pull h towards 0.
    const auto [a, b] = first_identical_rows(X);
    if (a >= 0)
      fail("fit: input rows " + std::to_string(a) + " and " + std::to_string(b) +
           " are identical; leave-one-out bandwidth selection would collapse towards 0 "
           "(remove or merge duplicate rows, or use bandwidth_rule = scott|silverman|fixed)");
  }

  summary_ = FitSummary{};
  index_.reset();
  grid_.reset();
  X_ = X;
  Z_ = Z;
  set_groups(groups);
  h_.resize(0);
  try {
    const Eigen::VectorXd h = select_bandwidth();
    summary_.tuned_bandwidth = h;
    h_ = h * options_.bandwidth_scale;
    build_accelerators(true);
  } catch (...) {
    X_.resize(0, 0);
    Z_.resize(0, 0);
    set_groups({});
    throw;
  }
  summary_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// ---------------------------------------------------------------------------------
// Accelerators: kd-tree (truncated, and grid fallback) and the grid.

void NadarayaWatson::build_accelerators(bool eager) {
  index_.reset();
  grid_.reset();
  index_once_ = std::make_unique<std::once_flag>();
  grid_once_ = std::make_unique<std::once_flag>();
  if (!eager) return;
  index();
  if (evaluation_for(X_.cols()) == Evaluation::Grid) std::call_once(*grid_once_, [this] { grid_ = make_grid(&summary_); });
}

const NadarayaWatson::Index* NadarayaWatson::index() const {
  std::call_once(*index_once_, [this] {
    if (evaluation_for(X_.cols()) != Evaluation::Exact) index_ = std::make_unique<Index>(X_, h_, Z_, groups_);
  });
  return index_.get();
}

const NadarayaWatson::Grid* NadarayaWatson::grid() const {
  std::call_once(*grid_once_, [this] { grid_ = make_grid(nullptr); });
  return grid_.get();
}

std::unique_ptr<NadarayaWatson::Grid> NadarayaWatson::make_grid(FitSummary* summary) const {
  const int dim = static_cast<int>(X_.cols());
  const double r = options_.truncation_radius;
  // The box is padded by the truncation radius: beyond it the sums are exactly 0.
  const Eigen::VectorXd pad = r * h_;
  auto g = std::make_unique<Grid>();
  g->grid = RegularGrid::covering(X_.colwise().minCoeff().transpose() - pad,
                                  X_.colwise().maxCoeff().transpose() + pad,
                                  h_ / options_.grid_nodes_per_bandwidth, options_.grid_max_nodes,
                                  Z_.cols() + 1, kName);
  const RegularGrid& geometry = g->grid;
  const Eigen::Index n_nodes = geometry.node_count();
  double nodes_per_bandwidth = std::numeric_limits<double>::infinity();
  for (int k = 0; k < dim; ++k) nodes_per_bandwidth = std::min(nodes_per_bandwidth, h_(k) / geometry.spacing(k));
  if (summary) {
    summary->grid_nodes = n_nodes;
    summary->grid_nodes_per_bandwidth = nodes_per_bandwidth;
  }
  // `auto` drops a grid coarser than one node per h (the node cap binds, e.g. a tiny LOO
  // bandwidth): it would send nearly every query to the kd-tree anyway.
  if (options_.evaluation == Evaluation::Auto && nodes_per_bandwidth < kAutoMinNodesPerBandwidth) {
    if (summary) summary->grid_nodes = 0;
    return nullptr;
  }

  // Splat each training row onto the nodes inside its truncation ball. The Gaussian is
  // separable: per dimension the 1-D factors are computed once per row and multiplied.
  const Eigen::Index width = geometry.width(), d_out = Z_.cols();
  std::vector<double> acc(static_cast<std::size_t>(n_nodes * width), 0.0);
  const double r2 = r * r;
  std::array<std::vector<double>, 3> e2, gauss;  // scaled squared distance, exp(-e2/2)
  std::array<Eigen::Index, 3> first{0, 0, 0}, count{1, 1, 1};
  for (Eigen::Index i = 0; i < X_.rows(); ++i) {
    for (int k = 0; k < 3; ++k) {
      if (k >= dim) {
        first[k] = 0; count[k] = 1;
        e2[k].assign(1, 0.0); gauss[k].assign(1, 1.0);
        continue;
      }
      const double x = X_(i, k), reach = r * h_(k);
      const double lo = geometry.lo(k), spacing = geometry.spacing(k);
      const Eigen::Index a = std::max<Eigen::Index>(0, static_cast<Eigen::Index>(std::ceil((x - reach - lo) / spacing)));
      const Eigen::Index b = std::min<Eigen::Index>(geometry.nodes(k) - 1, static_cast<Eigen::Index>(std::floor((x + reach - lo) / spacing)));
      first[k] = a;
      count[k] = std::max<Eigen::Index>(0, b - a + 1);
      e2[k].resize(static_cast<std::size_t>(count[k]));
      gauss[k].resize(static_cast<std::size_t>(count[k]));
      for (Eigen::Index j = 0; j < count[k]; ++j) {
        const double u = (geometry.coordinate(k, a + j) - x) / h_(k);
        e2[k][static_cast<std::size_t>(j)] = u * u;
        gauss[k][static_cast<std::size_t>(j)] = std::exp(-0.5 * u * u);
      }
    }
    const double* z = Z_.data() + i * d_out;
    for (Eigen::Index j0 = 0; j0 < count[0]; ++j0)
      for (Eigen::Index j1 = 0; j1 < count[1]; ++j1) {
        const double e01 = e2[0][j0] + e2[1][j1];
        if (e01 >= r2) continue;
        const double g01 = gauss[0][j0] * gauss[1][j1];
        for (Eigen::Index j2 = 0; j2 < count[2]; ++j2) {
          if (e01 + e2[2][j2] >= r2) continue;
          const double w = g01 * gauss[2][j2];
          const Eigen::Index node = (first[0] + j0) * geometry.stride(0) +
                                    (first[1] + j1) * geometry.stride(1) + (first[2] + j2);
          double* cell = acc.data() + node * width;
          cell[0] += w;
          for (Eigen::Index c = 0; c < d_out; ++c) cell[1 + c] += w * z[c];
        }
      }
  }
  g->grid.values().assign(acc.begin(), acc.end());
  return g;
}

// ---------------------------------------------------------------------------------
// Predict

void NadarayaWatson::check_queries(const char* what, const MatrixRef& Xq, const Eigen::Ref<Eigen::MatrixXd>& out) const {
  const std::string w(what);
  if (Xq.cols() != X_.cols())
    fail(w + ": queries have " + std::to_string(Xq.cols()) + " columns, the model was fitted on " +
         std::to_string(X_.cols()));
  if (out.rows() != Xq.rows() || out.cols() != Z_.cols())
    fail(w + ": output is " + std::to_string(out.rows()) + " x " + std::to_string(out.cols()) + ", expected " +
         std::to_string(Xq.rows()) + " x " + std::to_string(Z_.cols()));
  require_finite(Xq, kName, w + ": queries");
}

void NadarayaWatson::predict(const MatrixRef& Xq, Eigen::Ref<Eigen::MatrixXd> out) const {
  require_fitted("predict");
  check_queries("predict", Xq, out);
  if (Xq.rows() == 0) return;
  switch (evaluation_for(X_.cols())) {
    case Evaluation::Auto:  // resolved by evaluation_for
    case Evaluation::Exact: predict_exact(Xq, out); return;
    case Evaluation::Truncated: predict_truncated(Xq, {}, out); return;
    case Evaluation::Grid:
      if (grid()) predict_grid(Xq, out);
      else predict_truncated(Xq, {}, out);  // `auto` found the grid too coarse
      return;
  }
}

void NadarayaWatson::predict_exact(const MatrixRef& Xq, Eigen::Ref<Eigen::MatrixXd> out) const {
  const RowMatrix XsT = (X_ * h_.cwiseInverse().asDiagonal()).transpose();
  const RowMatrix U = Xq * h_.cwiseInverse().asDiagonal();
  exact_rows(XsT, Z_, U, nullptr, out);
}

// `rows` empty: every query row; else only those rows of Xq (the grid's fallbacks).
void NadarayaWatson::predict_truncated(const MatrixRef& Xq, const std::vector<Eigen::Index>& rows,
                                       Eigen::Ref<Eigen::MatrixXd> out, const double* group_weight) const {
  const Eigen::Index d = X_.cols(), d_out = Z_.cols();
  const double radius2 = options_.truncation_radius * options_.truncation_radius;
  Eigen::VectorXd u(d), f(d_out);
  Eigen::VectorXf v(d);
  const Eigen::Index m = rows.empty() ? Xq.rows() : static_cast<Eigen::Index>(rows.size());
  const Index& ix = *index();
  for (Eigen::Index j = 0; j < m; ++j) {
    const Eigen::Index q = rows.empty() ? j : rows[static_cast<std::size_t>(j)];
    u = Xq.row(q).transpose().cwiseQuotient(h_);
    ix.query(u, v);
    truncated_row(ix.tree, ix.targets, radius2, v.data(), Skip{}, f.data(),
                  group_weight ? ix.groups.data() : nullptr, group_weight);
    out.row(q) = f.transpose();
  }
}

void NadarayaWatson::set_groups(const std::vector<int>& groups) {
  groups_ = groups;
  group_count_ = groups.empty() ? 0 : *std::max_element(groups.begin(), groups.end()) + 1;
}

void NadarayaWatson::predict_grouped(const MatrixRef& Xq, const VectorRef& group_weights,
                                     Eigen::Ref<Eigen::MatrixXd> out) const {
  require_fitted("predict_grouped");
  if (group_count_ == 0) fail("predict_grouped: the model was fitted without groups; use fit_grouped()");
  if (group_weights.size() != group_count_)
    fail("predict_grouped: " + std::to_string(group_weights.size()) + " group weights, the model has " +
         std::to_string(group_count_) + " groups");
  for (Eigen::Index g = 0; g < group_weights.size(); ++g)
    if (!(group_weights[g] > 0) || !std::isfinite(group_weights[g]))
      fail("predict_grouped: group weight " + std::to_string(g) + " is " + fmt(group_weights[g]) +
           ", expected finite and > 0");
  check_queries("predict_grouped", Xq, out);
  if (Xq.rows() == 0) return;
  if (!index()) {  // evaluation = exact
    Eigen::RowVectorXd row_weight(X_.rows());
    for (Eigen::Index i = 0; i < X_.rows(); ++i) row_weight[i] = group_weights[groups_[static_cast<std::size_t>(i)]];
    const RowMatrix XsT = (X_ * h_.cwiseInverse().asDiagonal()).transpose();
    const RowMatrix U = Xq * h_.cwiseInverse().asDiagonal();
    exact_rows(XsT, Z_, U, nullptr, out, &row_weight);
    return;
  }
  predict_truncated(Xq, {}, out, group_weights.data());  // grid mode too: the grid holds unweighted sums
}

namespace {

// nanoflann result set for predict_group_sums: per-group kernel sums during the radius search,
// weights shifted as KernelAccumulator's (w = exp(-(|u|^2 - shift)/2)).
template <class T>
struct GroupAccumulator {
  T radius2;
  const T* Z;
  Eigen::Index d_out;
  const int* group;
  double* den;   // G
  double* num;   // G x d_out, row-major
  double shift = 0.0;
  std::size_t count = 0;

  std::size_t size() const { return count; }
  bool full() const { return true; }
  T worstDist() const { return radius2; }
  void widen(T r2, double s) {  // the far path's search (nothing was added)
    radius2 = r2;
    shift = s;
  }
  bool addPoint(T dist2, std::uint32_t i) {
    if (dist2 >= radius2) return true;
    const double w = std::exp(-0.5 * (static_cast<double>(dist2) - shift));
    const int g = group[i];
    den[g] += w;
    const T* z = Z + static_cast<Eigen::Index>(i) * d_out;
    double* n = num + static_cast<Eigen::Index>(g) * d_out;
    for (Eigen::Index c = 0; c < d_out; ++c) n[c] += w * z[c];
    ++count;
    return true;
  }
};

// The search of a group-sums query with result set `acc` (GroupAccumulator, RowCollector): the rows
// within the radius, or, a query with no row there (far), the same relative cut-off around the
// nearest row: acc.widen(nearest + r^2, nearest). The radius search that finds nothing costs a
// whole traversal, so after a far query the next one asks for the nearest row first (`far` in: the
// hint; far queries come in runs, e.g. a motion unlike the training data). Either order takes the
// same path with the same rows: the search finds nothing exactly when the nearest row is not inside
// the radius (and should the radius search's float pruning miss a row the nearest-row search saw
// right at the radius, the far path runs as it would have). `far` out: whether it was far.
// Returns the shift (0 near, the nearest row's squared distance far).
template <class Acc>
double search_in_reach(const KdTree<float>& tree, const float* v, Acc& acc, bool& far) {
  const nanoflann::SearchParams unsorted(32, 0.0f, false);
  std::uint32_t idx = 0;
  float dmin2 = 0;
  if (far) {
    tree.knnSearch(v, 1, &idx, &dmin2);
    far = !(dmin2 < acc.radius2);
    if (!far) {
      tree.findNeighbors(acc, v, unsorted);
      far = acc.size() == 0;
    }
  } else {
    tree.findNeighbors(acc, v, unsorted);
    if (acc.size() == 0) {
      tree.knnSearch(v, 1, &idx, &dmin2);
      far = true;
    }
  }
  if (!far) return 0.0;
  acc.widen(std::nextafter(dmin2 + acc.radius2, std::numeric_limits<float>::infinity()), dmin2);
  tree.findNeighbors(acc, v, unsorted);
  return dmin2;
}

// One group's part of predict_group_sums: log_mass = log D + log_offset and, in output columns
// [begin, end), the mean num / D written to row `row` of `means`; -inf and NaN without mass.
void write_group(double D, const double* num, double log_offset, Eigen::Index begin, Eigen::Index end,
                 double& log_mass, Eigen::Ref<Eigen::MatrixXd> means, Eigen::Index row) {
  if (D > 0) {
    log_mass = std::log(D) + log_offset;
    for (Eigen::Index c = begin; c < end; ++c) means(row, c) = num[c] / D;
  } else {
    log_mass = -std::numeric_limits<double>::infinity();
    for (Eigen::Index c = begin; c < end; ++c) means(row, c) = std::numeric_limits<double>::quiet_NaN();
  }
}

}  // namespace

void NadarayaWatson::predict_group_sums(const MatrixRef& Xq, Eigen::Ref<Eigen::MatrixXd> log_mass,
                                        Eigen::Ref<Eigen::MatrixXd> means) const {
  require_fitted("predict_group_sums");
  if (group_count_ == 0) fail("predict_group_sums: the model was fitted without groups; use fit_grouped()");
  const Eigen::Index m = Xq.rows(), G = group_count_, d_out = Z_.cols(), d = X_.cols();
  if (Xq.cols() != d || log_mass.rows() != m || log_mass.cols() != G || means.rows() != m * G ||
      means.cols() != d_out)
    fail("predict_group_sums: queries " + std::to_string(Xq.rows()) + " x " + std::to_string(Xq.cols()) +
         ", log_mass " + std::to_string(log_mass.rows()) + " x " + std::to_string(log_mass.cols()) + ", means " +
         std::to_string(means.rows()) + " x " + std::to_string(means.cols()) + "; expected m x " +
         std::to_string(d) + ", m x " + std::to_string(G) + " and (m*" + std::to_string(G) + ") x " +
         std::to_string(d_out));
  if (!Xq.allFinite()) fail("predict_group_sums: a query value is not finite");
  std::vector<double> den(static_cast<std::size_t>(G)), num(static_cast<std::size_t>(G * d_out));
  const auto finish = [&](Eigen::Index q, double shift) {
    for (Eigen::Index g = 0; g < G; ++g)
      write_group(den[static_cast<std::size_t>(g)], num.data() + g * d_out, -0.5 * shift, 0, d_out, log_mass(q, g), means,
                  q * G + g);
  };
  const Index* ix = index();
  if (!ix) {  // evaluation = exact: every training row
    for (Eigen::Index q = 0; q < m; ++q) {
      const Eigen::ArrayXd d2 =
          ((X_.rowwise() - Xq.row(q)).array().rowwise() / h_.transpose().array()).square().rowwise().sum();
      const double shift = d2.minCoeff();
      std::fill(den.begin(), den.end(), 0.0);
      std::fill(num.begin(), num.end(), 0.0);
      for (Eigen::Index i = 0; i < X_.rows(); ++i) {
        const double w = std::exp(-0.5 * (d2[i] - shift));
        const int g = groups_[static_cast<std::size_t>(i)];
        den[static_cast<std::size_t>(g)] += w;
        for (Eigen::Index c = 0; c < d_out; ++c) num[static_cast<std::size_t>(g * d_out + c)] += w * Z_(i, c);
      }
      finish(q, shift);
    }
    return;
  }
  const double radius2 = options_.truncation_radius * options_.truncation_radius;
  Eigen::VectorXd u(d);
  Eigen::VectorXf v(d);
  bool far = far_hint_->load(std::memory_order_relaxed);
  for (Eigen::Index q = 0; q < m; ++q) {
    u = Xq.row(q).transpose().cwiseQuotient(h_);
    ix->query(u, v);
    std::fill(den.begin(), den.end(), 0.0);
    std::fill(num.begin(), num.end(), 0.0);
    GroupAccumulator<float> acc{static_cast<float>(radius2), ix->targets.data(), d_out, ix->groups.data(),
                                den.data(), num.data()};
    const double shift = search_in_reach(ix->tree, v.data(), acc, far);  // far: this query's, the next one's hint
    finish(q, shift);
  }
  // Written only when it changes: trackers on other threads share the model (and this line).
  if (far != far_hint_->load(std::memory_order_relaxed)) far_hint_->store(far, std::memory_order_relaxed);
}

namespace {

// nanoflann result set for predict_group_sums_reweighted: the rows inside the radius and their
// scaled squared distances, in the order the traversal meets them (the order GroupAccumulator
// adds them, so the first sums come out the same).
template <class T>
struct RowCollector {
  T radius2;
  std::vector<std::uint32_t>* rows;
  std::vector<double>* dist2;
  std::size_t size() const { return rows->size(); }
  bool full() const { return true; }
  T worstDist() const { return radius2; }
  void widen(T r2, double /*shift: the caller's*/) { radius2 = r2; }
  bool addPoint(T d2, std::uint32_t i) {
    if (d2 >= radius2) return true;
    rows->push_back(i);
    dist2->push_back(d2);
    return true;
  }
};

}  // namespace

void NadarayaWatson::predict_group_sums_reweighted(const MatrixRef& xq, const RowLogWeights& row_log_weights,
                                                   Eigen::Ref<Eigen::MatrixXd> log_mass,
                                                   Eigen::Ref<Eigen::MatrixXd> means,
                                                   Eigen::Ref<Eigen::MatrixXd> log_mass2,
                                                   Eigen::Ref<Eigen::MatrixXd> means2, Columns columns,
                                                   Columns columns2) const {
  const char* what = "predict_group_sums_reweighted";
  require_fitted(what);
  if (group_count_ == 0) fail(std::string(what) + ": the model was fitted without groups; use fit_grouped()");
  const Eigen::Index G = group_count_, d_out = Z_.cols(), d = X_.cols();
  const auto shape = [](const Eigen::Ref<Eigen::MatrixXd>& m) {
    return std::to_string(m.rows()) + " x " + std::to_string(m.cols());
  };
  if (xq.rows() != 1 || xq.cols() != d || log_mass.rows() != 1 || log_mass.cols() != G || means.rows() != G ||
      means.cols() != d_out || log_mass2.rows() != 1 || log_mass2.cols() != G || means2.rows() != G ||
      means2.cols() != d_out)
    fail(std::string(what) + ": query " + std::to_string(xq.rows()) + " x " + std::to_string(xq.cols()) +
         ", log_mass " + shape(log_mass) + ", means " + shape(means) + ", log_mass2 " + shape(log_mass2) +
         ", means2 " + shape(means2) + "; expected 1 x " + std::to_string(d) + ", 1 x " + std::to_string(G) +
         " and " + std::to_string(G) + " x " + std::to_string(d_out) + " (twice)");
  for (Columns* c : {&columns, &columns2}) {
    if (c->end == -1) c->end = d_out;
    if (c->begin < 0 || c->begin > c->end || c->end > d_out)
      fail(std::string(what) + ": output columns [" + std::to_string(c->begin) + ", " + std::to_string(c->end) +
           ") are not within the " + std::to_string(d_out) + " outputs");
  }
  if (!xq.allFinite()) fail(std::string(what) + ": a query value is not finite");
  if (!row_log_weights) fail(std::string(what) + ": no row weights given");
  // Per-thread buffers (trackers on several threads share one model), in one block: one TLS
  // lookup per call.
  struct Buffers {
    std::vector<std::uint32_t> found;
    std::vector<double> d2, log_weight, den, num, den2, num2;
    std::vector<Eigen::Index> rows;
  };
  thread_local Buffers buffers;
  auto& [found, d2, log_weight, den, num, den2, num2, rows] = buffers;
  found.clear();
  d2.clear();
  const Index* ix = index();
  const float* targets = nullptr;
  const int* group = nullptr;
  double shift = 0;
  if (!ix) {  // evaluation = exact: every training row, in fit order
    for (Eigen::Index i = 0; i < X_.rows(); ++i) {
      found.push_back(static_cast<std::uint32_t>(i));
      d2.push_back(((X_.row(i) - xq.row(0)).array() / h_.transpose().array()).square().sum());
    }
    shift = *std::min_element(d2.begin(), d2.end());
  } else {
    const double radius2 = options_.truncation_radius * options_.truncation_radius;
    Eigen::VectorXd u = xq.row(0).transpose().cwiseQuotient(h_);
    Eigen::VectorXf v(d);
    ix->query(u, v);
    // The searches of predict_group_sums (the same rows, the same far-query hint).
    bool far = far_hint_->load(std::memory_order_relaxed);
    RowCollector<float> collect{static_cast<float>(radius2), &found, &d2};
    shift = search_in_reach(ix->tree, v.data(), collect, far);
    if (far != far_hint_->load(std::memory_order_relaxed)) far_hint_->store(far, std::memory_order_relaxed);
    targets = ix->targets.data();
    group = ix->groups.data();
  }
  rows.resize(found.size());
  for (std::size_t k = 0; k < found.size(); ++k)
    rows[k] = ix ? static_cast<Eigen::Index>(ix->fit_row[found[k]]) : static_cast<Eigen::Index>(found[k]);
  log_weight.assign(found.size(), 0.0);
  row_log_weights(rows, d2, log_weight);
  if (log_weight.size() != found.size())
    fail(std::string(what) + ": the row weights gave " + std::to_string(log_weight.size()) + " values for " +
         std::to_string(found.size()) + " rows");
  // The second sums' shift: the largest log weight of a row, so that no weight underflows.
  double top2 = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < found.size(); ++k) {
    if (std::isnan(log_weight[k]) || log_weight[k] == std::numeric_limits<double>::infinity())
      fail(std::string(what) + ": the log weight of row " + std::to_string(rows[k]) + " is " +
           std::to_string(log_weight[k]) + ", expected finite or -inf");
    top2 = std::max(top2, -0.5 * d2[k] + log_weight[k]);
  }
  den.assign(static_cast<std::size_t>(G), 0.0);
  den2.assign(static_cast<std::size_t>(G), 0.0);
  num.assign(static_cast<std::size_t>(G * d_out), 0.0);
  num2.assign(static_cast<std::size_t>(G * d_out), 0.0);
  for (std::size_t k = 0; k < found.size(); ++k) {
    const std::size_t i = found[k];
    const int g = ix ? group[i] : groups_[i];
    const double w = std::exp(-0.5 * (d2[k] - shift));
    const double w2 = std::isfinite(top2) ? std::exp(-0.5 * d2[k] + log_weight[k] - top2) : 0.0;
    den[static_cast<std::size_t>(g)] += w;
    den2[static_cast<std::size_t>(g)] += w2;
    double* n = num.data() + static_cast<Eigen::Index>(g) * d_out;
    double* n2 = num2.data() + static_cast<Eigen::Index>(g) * d_out;
    const auto add = [&](const auto* z) {  // one row's targets, contiguous (float in the index)
      for (Eigen::Index c = columns.begin; c < columns.end; ++c) n[c] += w * static_cast<double>(z[c]);
      if (w2 > 0)
        for (Eigen::Index c = columns2.begin; c < columns2.end; ++c) n2[c] += w2 * static_cast<double>(z[c]);
    };
    if (ix) add(targets + static_cast<Eigen::Index>(i) * d_out);
    else add(Z_.data() + static_cast<Eigen::Index>(i) * d_out);
  }
  for (Eigen::Index g = 0; g < G; ++g) {
    const std::size_t k = static_cast<std::size_t>(g);
    write_group(den[k], num.data() + g * d_out, -0.5 * shift, columns.begin, columns.end, log_mass(0, g), means, g);
    write_group(den2[k], num2.data() + g * d_out, top2, columns2.begin, columns2.end, log_mass2(0, g), means2, g);
  }
}

Eigen::Index NadarayaWatson::training_rows() const { return X_.rows(); }

void NadarayaWatson::predict_grid(const MatrixRef& Xq, Eigen::Ref<Eigen::MatrixXd> out) const {
  const RegularGrid& g = grid()->grid;
  const Eigen::Index d_out = Z_.cols(), d = X_.cols();
  std::vector<Eigen::Index> fallback;
  std::vector<double> acc(static_cast<std::size_t>(g.width()));
  std::array<double, RegularGrid::kMaxDim> q{};
  RegularGrid::Cell cell;
  for (Eigen::Index i = 0; i < Xq.rows(); ++i) {
    for (Eigen::Index k = 0; k < d; ++k) q[static_cast<std::size_t>(k)] = Xq(i, k);
    // Column 0 is the denominator: a corner no training row reaches means the cell
    // straddles the edge of the data's support, where only the kd-tree path is right.
    if (!g.locate(q.data(), cell) || !g.interpolate(cell, acc.data(), 0)) {
      fallback.push_back(i);
      continue;
    }
    const double inv = 1.0 / acc[0];
    for (Eigen::Index c = 0; c < d_out; ++c) out(i, c) = acc[static_cast<std::size_t>(1 + c)] * inv;
  }
  if (!fallback.empty()) predict_truncated(Xq, fallback, out);
}

// ---------------------------------------------------------------------------------
// State

std::string NadarayaWatson::fit_report() const {
  require_fitted("fit_report");
  std::string out = std::string(kName) + ": " + std::to_string(X_.rows()) + " rows, " + std::to_string(X_.cols()) +
                    " -> " + std::to_string(Z_.cols()) + ", bandwidth rule " +
                    (summary_.rule.empty() ? std::string("(loaded)") : summary_.rule) + ", h =";
  for (Eigen::Index d = 0; d < h_.size(); ++d) out += " " + fmt(h_[d]);
  return out;
}

std::vector<FitValue> NadarayaWatson::fit_values() const {
  require_fitted("fit_values");
  std::vector<FitValue> out{{"bandwidth", h_}};
  if (summary_.tuned_bandwidth.size() == h_.size()) out.push_back({"tuned_bandwidth", summary_.tuned_bandwidth});
  return out;
}

std::map<std::string, std::string> NadarayaWatson::scalar_bandwidth_parameters() const {
  return {{"bandwidth_mode", "scalar"}};
}

std::map<std::string, std::string> NadarayaWatson::fixed_bandwidth_parameters(double h) const {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", h);
  return {{"bandwidth_rule", "fixed"}, {"bandwidth", buf}};
}

std::optional<double> NadarayaWatson::scalar_bandwidth() const {
  require_fitted("scalar_bandwidth");
  if ((h_.array() - h_(0)).abs().maxCoeff() > 1e-12 * std::abs(h_(0))) return std::nullopt;
  return h_(0);
}

void NadarayaWatson::save(StateArchive& archive) const {
  require_fitted("save");
  archive.plugin = kName;
  archive.state_version = kStateVersion;
  archive.put("X", Eigen::MatrixXd(X_));
  archive.put("Z", Eigen::MatrixXd(Z_));
  archive.put("bandwidth", Eigen::MatrixXd(h_));
  archive.put("bandwidth_rule", summary_.rule);
  if (summary_.tuned_bandwidth.size() == h_.size())
    archive.put("tuned_bandwidth", Eigen::MatrixXd(summary_.tuned_bandwidth));
  archive.put("loo_error", summary_.loo_error);
  if (!groups_.empty()) {
    Eigen::MatrixXd g(static_cast<Eigen::Index>(groups_.size()), 1);
    for (std::size_t i = 0; i < groups_.size(); ++i) g(static_cast<Eigen::Index>(i), 0) = groups_[i];
    archive.put("groups", g);
  }
}

void NadarayaWatson::load(const StateArchive& archive) {
  archive.require_version(kName, kStateVersion);
  const Eigen::MatrixXd& X = archive.get_matrix("X");
  const Eigen::MatrixXd& Z = archive.get_matrix("Z");
  const Eigen::MatrixXd& h = archive.get_matrix("bandwidth");
  if (X.rows() < kMinRows || Z.rows() != X.rows() || X.cols() < 1 || Z.cols() < 1)
    fail("load: archive holds X " + std::to_string(X.rows()) + " x " + std::to_string(X.cols()) +
         " and Z " + std::to_string(Z.rows()) + " x " + std::to_string(Z.cols()) +
         "; expected the same number (>= 3) of rows");
  if (h.cols() != 1 || h.rows() != X.cols() || !(h.array() > 0).all() || !h.allFinite())
    fail("load: 'bandwidth' must be a positive " + std::to_string(X.cols()) + " x 1 column");
  if (options_.evaluation == Evaluation::Grid && X.cols() > 3)
    fail("load: evaluation = grid supports input dimension <= 3, the archive has " +
         std::to_string(X.cols()) + "; use evaluation = truncated");
  std::vector<int> groups;
  if (archive.has("groups")) {  // written by fit_grouped() (plugin 1.1)
    const Eigen::MatrixXd& g = archive.get_matrix("groups");
    if (g.rows() != X.rows() || g.cols() != 1)
      fail("load: 'groups' must be a " + std::to_string(X.rows()) + " x 1 column (one label per row)");
    groups.resize(static_cast<std::size_t>(g.rows()));
    for (Eigen::Index i = 0; i < g.rows(); ++i) {
      if (!(g(i, 0) >= 0 && g(i, 0) < kMaxGroups) || g(i, 0) != std::floor(g(i, 0)))
        fail("load: group label of row " + std::to_string(i) + " is " + fmt(g(i, 0)) + ", expected an integer in [0, " +
             std::to_string(kMaxGroups) + ")");
      groups[static_cast<std::size_t>(i)] = static_cast<int>(g(i, 0));
    }
  }
  // The copies change the layout (the archive's matrices are column-major, X_ and Z_ keep rows
  // contiguous), so they are written into fresh memory: size both first and advise them for
  // huge pages together before writing (sdk/memory.hpp: first-touch page faults were a third
  // of a fresh process's model load). Assigning to the sized matrices does not reallocate.
  X_.resize(X.rows(), X.cols());
  Z_.resize(Z.rows(), Z.cols());
  advise_huge_pages({fresh_buffer(X_), fresh_buffer(Z_)});
  X_ = X;
  Z_ = Z;
  set_groups(groups);
  h_ = h.col(0);
  summary_ = FitSummary{};
  summary_.rule = archive.has("bandwidth_rule") ? archive.get_string("bandwidth_rule") : "";
  if (archive.has("tuned_bandwidth")) summary_.tuned_bandwidth = archive.get_matrix("tuned_bandwidth").col(0);
  if (archive.has("loo_error")) summary_.loo_error = archive.get_real("loo_error");
  build_accelerators(false);
}

}  // namespace manitrack::plugins
