#include "laplacian_eigenmaps/laplacian_eigenmaps.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>

#include <Eigen/SparseCholesky>
#include <Spectra/MatOp/SparseSymMatProd.h>
#include <Spectra/SymEigsShiftSolver.h>
#include <Spectra/SymEigsSolver.h>

#include "manitrack/sdk/checks.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::plugins {
namespace {

using Index = Eigen::Index;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

std::string where() { return std::string("plugin '") + LaplacianEigenmaps::kName + "'"; }

// Rows per distance tile: 128 x N doubles stays in the tens of MB for N = 10^4..10^5.
constexpr Index kTileRows = 128;

// Calls visit(i, d2_row) for every row i of A, where d2_row[j] is the squared distance
// |A_i - B_j|^2 computed as |a|^2 + |b|^2 - 2 a.b from one GEMM per tile (clamped at 0).
// The expansion loses precision for near-duplicates, so callers recompute the few
// distances they keep exactly (exact_d2).
template <class Visit>
void scan_distance_tiles(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, Visit&& visit) {
  const Eigen::MatrixXd Bt = B.transpose();
  const Eigen::VectorXd nb = B.rowwise().squaredNorm();
  RowMatrix G;
  for (Index r0 = 0; r0 < A.rows(); r0 += kTileRows) {
    const Index rows = std::min(kTileRows, A.rows() - r0);
    G.noalias() = A.middleRows(r0, rows) * Bt;
    for (Index r = 0; r < rows; ++r) {
      const double na = A.row(r0 + r).squaredNorm();
      double* g = G.row(r).data();
      for (Index j = 0; j < B.rows(); ++j) g[j] = std::max(0.0, na + nb[j] - 2.0 * g[j]);
      visit(r0 + r, static_cast<const double*>(g));
    }
  }
}

double exact_d2(const Eigen::MatrixXd& A, Index i, const Eigen::MatrixXd& B, Index j) {
  return (A.row(i) - B.row(j)).squaredNorm();
}

// Neighbour lists: row i's neighbours are idx[i*k .. i*k+k), ascending distance.
struct Neighbours {
  int k = 0;
  std::vector<Index> idx;
  std::vector<double> d2;
};

// Exact k nearest rows of B for every row of A, skipping pairs with excluded(i, j).
// Ties are broken by the lower index (candidates are scanned in index order and only a
// strictly smaller distance displaces), so the result is deterministic.
template <class Excluded>
Neighbours knn(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, int k, Excluded&& excluded) {
  Neighbours nb;
  nb.k = k;
  nb.idx.assign(static_cast<std::size_t>(A.rows()) * k, -1);
  nb.d2.assign(static_cast<std::size_t>(A.rows()) * k, std::numeric_limits<double>::infinity());
  scan_distance_tiles(A, B, [&](Index i, const double* d2) {
    Index* bi = nb.idx.data() + i * k;
    double* bd = nb.d2.data() + i * k;
    for (Index j = 0; j < B.rows(); ++j) {
      if (!(d2[j] < bd[k - 1]) || excluded(i, j)) continue;
      int p = k - 1;
      while (p > 0 && d2[j] < bd[p - 1]) {
        bd[p] = bd[p - 1];
        bi[p] = bi[p - 1];
        --p;
      }
      bd[p] = d2[j];
      bi[p] = j;
    }
    if (bi[k - 1] < 0) {
      throw Error(where() + ": graph row " + std::to_string(i) + " has fewer than k = " +
                  std::to_string(k) +
                  " allowed neighbour candidates (temporal_exclusion removes too many); lower k or "
                  "temporal_exclusion");
    }
    for (int p = 0; p < k; ++p) bd[p] = exact_d2(A, i, B, bi[p]);
  });
  return nb;
}

struct UnionFind {
  std::vector<Index> parent;
  explicit UnionFind(Index n) : parent(static_cast<std::size_t>(n)) {
    std::iota(parent.begin(), parent.end(), Index{0});
  }
  Index find(Index x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  bool unite(Index a, Index b) {
    a = find(a);
    b = find(b);
    if (a == b) return false;
    if (a > b) std::swap(a, b);  // the smaller index is the root: deterministic labels
    parent[b] = a;
    return true;
  }
};

struct Edge {
  Index i, j;  // i < j
  double d2;
  bool bridge = false;  // added by connect = bridge: weighted with t_bridge
};

std::vector<Edge> union_edges(const Neighbours& nb, Index n) {
  std::vector<Edge> edges;
  edges.reserve(static_cast<std::size_t>(n) * nb.k);
  for (Index i = 0; i < n; ++i) {
    for (int p = 0; p < nb.k; ++p) {
      const Index j = nb.idx[i * nb.k + p];
      edges.push_back({std::min(i, j), std::max(i, j), nb.d2[i * nb.k + p]});
    }
  }
  std::sort(edges.begin(), edges.end(),
            [](const Edge& a, const Edge& b) { return a.i != b.i ? a.i < b.i : a.j < b.j; });
  edges.erase(std::unique(edges.begin(), edges.end(),
                          [](const Edge& a, const Edge& b) { return a.i == b.i && a.j == b.j; }),
              edges.end());
  return edges;
}

// Component label (root index) per row and the component sizes, largest first.
std::vector<Index> component_sizes(UnionFind& uf, Index n) {
  std::vector<Index> count(static_cast<std::size_t>(n), 0);
  for (Index i = 0; i < n; ++i) ++count[uf.find(i)];
  std::vector<Index> sizes;
  for (Index c : count)
    if (c > 0) sizes.push_back(c);
  std::sort(sizes.rbegin(), sizes.rend());
  return sizes;
}

std::string sizes_text(const std::vector<Index>& sizes) {
  std::ostringstream os;
  for (std::size_t c = 0; c < sizes.size() && c < 8; ++c) os << (c ? ", " : "") << sizes[c];
  if (sizes.size() > 8) os << ", ...";
  return os.str();
}

// Spectra shift-and-invert operator: y = (A - sigma I)^-1 x by a sparse LDL^T
// factorisation (A = L_sym is symmetric positive semi-definite, sigma < 0 makes the
// shifted matrix positive definite, so LDL^T needs no pivoting).
class ShiftInvertLdlt {
 public:
  using Scalar = double;
  explicit ShiftInvertLdlt(const Eigen::SparseMatrix<double>& A) : A_(A) {}
  Index rows() const { return A_.rows(); }
  Index cols() const { return A_.cols(); }
  void set_shift(double sigma) {
    Eigen::SparseMatrix<double> I(A_.rows(), A_.cols());
    I.setIdentity();
    const Eigen::SparseMatrix<double> shifted = A_ - sigma * I;
    ldlt_.compute(shifted);
    if (ldlt_.info() != Eigen::Success) {
      throw Error(where() + ": the sparse LDL^T factorisation of the shifted normalised Laplacian "
                            "failed (numerically singular graph); try eigensolver = lanczos");
    }
  }
  void perform_op(const double* x_in, double* y_out) const {
    Eigen::Map<const Eigen::VectorXd> x(x_in, A_.rows());
    Eigen::Map<Eigen::VectorXd> y(y_out, A_.rows());
    y = ldlt_.solve(x);
  }

 private:
  const Eigen::SparseMatrix<double>& A_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt_;
};

// Wraps a Spectra operator so that it acts on the complement of u0 (unit norm): y =
// P op(P x), P = I - u0 u0^T. Deflating the trivial eigenvector u0 = D^1/2 1 / |.|
// exactly keeps it out of the result even when the graph is nearly disconnected and a
// second eigenvalue is numerically indistinguishable from 0.
template <class Op>
class Deflated {
 public:
  using Scalar = double;
  Deflated(Op& op, const Eigen::VectorXd& u0) : op_(op), u0_(u0), tmp_(u0.size()) {}
  Index rows() const { return op_.rows(); }
  Index cols() const { return op_.cols(); }
  void set_shift(double sigma) { op_.set_shift(sigma); }
  void perform_op(const double* x_in, double* y_out) const {
    Eigen::Map<const Eigen::VectorXd> x(x_in, u0_.size());
    Eigen::Map<Eigen::VectorXd> y(y_out, u0_.size());
    tmp_ = x - u0_ * u0_.dot(x);
    op_.perform_op(tmp_.data(), y_out);
    y -= u0_ * u0_.dot(y);
  }

 private:
  Op& op_;
  const Eigen::VectorXd& u0_;
  mutable Eigen::VectorXd tmp_;
};

const char* info_text(Spectra::CompInfo info) {
  switch (info) {
    case Spectra::CompInfo::Successful: return "successful";
    case Spectra::CompInfo::NotComputed: return "not computed";
    case Spectra::CompInfo::NotConverging: return "did not converge";
    case Spectra::CompInfo::NumericalIssue: return "numerical issue";
  }
  return "unknown";
}

using Options = LaplacianEigenmaps::Options;

// Step 1: which rows form the graph. Recording id per row; graph rows = every subsample-th frame
// of each recording, the others are interpolated at the end (step 6).
struct Rows {
  std::vector<int> recording;
  std::vector<Index> graph, other;
};

Rows split_rows(Index N, const std::vector<Index>& sequence_starts, const Options& o) {
  Rows rows;
  rows.recording.resize(static_cast<std::size_t>(N));
  for (std::size_t s = 0; s < sequence_starts.size(); ++s) {
    const Index begin = sequence_starts[s];
    const Index end = sequence_end(sequence_starts, s, N);
    for (Index r = begin; r < end; ++r) {
      rows.recording[r] = static_cast<int>(s);
      ((r - begin) % o.subsample == 0 ? rows.graph : rows.other).push_back(r);
    }
  }
  return rows;
}

// The graph over the rows P (one per graph row) as it is built up by steps 2-4.
struct Graph {
  Index n = 0;
  int k = 0;                  // neighbours actually used (connect = grow may raise it)
  Neighbours nb;              // kNN lists of the final k
  std::vector<Edge> edges;    // undirected, kNN union, then bridge and join edges
  UnionFind uf{0};
  std::vector<Index> sizes;   // component sizes, largest first
  double t = 0;               // heat width of kNN and join edges
  double t_bridge = 0;        // heat width of bridge edges (0: none)
};

// Step 2: the union-symmetrised kNN graph; connect = grow doubles k until one component remains.
template <class Excluded>
Graph knn_graph(const Eigen::MatrixXd& P, const Options& o, Excluded&& excluded, std::ostringstream& report) {
  Graph g;
  g.n = P.rows();
  g.k = o.k;
  for (;;) {
    g.nb = knn(P, P, g.k, excluded);
    g.edges = union_edges(g.nb, g.n);
    g.uf = UnionFind(g.n);
    for (const Edge& e : g.edges) g.uf.unite(e.i, e.j);
    g.sizes = component_sizes(g.uf, g.n);
    if (g.sizes.size() == 1 || o.connect != LaplacianEigenmaps::Connect::Grow) break;
    if (g.k >= g.n - 1)
      throw Error(where() + ": the kNN graph stays disconnected (" + std::to_string(g.sizes.size()) +
                  " components) even at k = " + std::to_string(g.k) +
                  " because temporal_exclusion forbids every joining edge; lower temporal_exclusion");
    report << "  k = " << g.k << ": " << g.sizes.size() << " components (" << sizes_text(g.sizes)
           << "), growing k\n";
    g.k = static_cast<int>(std::min<Index>(2 * static_cast<Index>(g.k), g.n - 1));
  }
  return g;
}

// Step 2b: the heat width t, given or the mean squared kNN distance.
double heat_width(const Graph& g, const Options& o) {
  if (o.t != 0.0) return o.t;
  double sum = 0;
  for (double d : g.nb.d2) sum += d;
  const double t = sum / static_cast<double>(g.nb.d2.size());
  if (!(t > 0))
    throw Error(where() + ": every k-nearest-neighbour distance is zero (the poses are duplicates of "
                          "each other), so t cannot be chosen from the data; remove duplicate poses");
  return t;
}

// Step 3 (connect = bridge): every graph row also links to its k nearest rows in other
// components, weighted with their own heat width t_bridge (mean squared bridge distance):
// components that are far apart in pose space (e.g. styles of one activity) are glued along
// their most similar poses instead of hanging on one weak edge.
template <class Excluded>
void bridge_components(const Eigen::MatrixXd& P, Graph& g, Excluded&& excluded, std::ostringstream& report) {
  const Index n = g.n;
  std::vector<Index> label(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) label[i] = g.uf.find(i);
  const int kb = static_cast<int>(std::min<Index>(g.k, n - g.sizes.front()));
  const Neighbours cross = knn(P, P, kb, [&](Index i, Index j) { return label[i] == label[j] || excluded(i, j); });
  double sum = 0;
  for (double d : cross.d2) sum += d;
  g.t_bridge = sum / static_cast<double>(cross.d2.size());
  if (!(g.t_bridge > 0)) g.t_bridge = g.t;
  std::vector<Edge> bridges = union_edges(cross, n);
  for (Edge& e : bridges) {
    e.bridge = true;
    g.uf.unite(e.i, e.j);
  }
  report << "  graph has " << g.sizes.size() << " components (" << sizes_text(g.sizes) << "); bridged with "
         << bridges.size() << " edges to the " << kb << " nearest rows of other components, t_bridge = "
         << g.t_bridge << " = " << g.t_bridge / g.t << " t\n";
  g.edges.insert(g.edges.end(), bridges.begin(), bridges.end());
  g.sizes = component_sizes(g.uf, n);
}

// Step 4 (connect = join, and after bridge): Boruvka rounds, each component adds its shortest
// allowed edge to another component until one remains.
template <class Excluded>
void join_components(const Eigen::MatrixXd& P, Graph& g, Excluded&& excluded, std::ostringstream& report) {
  const Index n = g.n;
  report << "  graph has " << g.sizes.size() << " components (" << sizes_text(g.sizes) << "); joining\n";
  std::size_t added = 0;
  double longest = 0;
  while (g.sizes.size() > 1) {
    std::vector<Index> label(static_cast<std::size_t>(n));
    for (Index i = 0; i < n; ++i) label[i] = g.uf.find(i);
    std::vector<Edge> best(static_cast<std::size_t>(n), Edge{-1, -1, std::numeric_limits<double>::infinity()});
    scan_distance_tiles(P, P, [&](Index i, const double* d2) {
      Edge& b = best[label[i]];
      for (Index j = 0; j < n; ++j)
        if (d2[j] < b.d2 && label[j] != label[i] && !excluded(i, j)) b = Edge{i, j, d2[j]};
    });
    bool progress = false;
    for (Index c = 0; c < n; ++c) {
      Edge e = best[c];
      if (e.i < 0) continue;
      if (g.uf.unite(e.i, e.j)) {
        e.d2 = exact_d2(P, e.i, P, e.j);
        if (e.i > e.j) std::swap(e.i, e.j);
        g.edges.push_back(e);
        longest = std::max(longest, e.d2);
        ++added;
        progress = true;
      }
    }
    if (!progress)
      throw Error(where() + ": cannot join the graph's components: temporal_exclusion forbids every "
                            "edge between them; lower temporal_exclusion");
    g.sizes = component_sizes(g.uf, n);
  }
  report << "  joined with " << added << (added == 1 ? " edge" : " edges") << " (longest squared distance " << longest
         << " = " << longest / g.t << " t, weight " << std::exp(-longest / g.t) << ")\n";
}

// Step 5a: W (symmetric) and the degrees. Weights are floored at the smallest normal double so a
// very long join edge cannot underflow to a cut.
Eigen::VectorXd build_affinity(const Graph& g, Eigen::SparseMatrix<double>& W) {
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(g.edges.size() * 2);
  Eigen::VectorXd degree = Eigen::VectorXd::Zero(g.n);
  for (const Edge& e : g.edges) {
    const double w = std::max(std::exp(-e.d2 / (e.bridge ? g.t_bridge : g.t)), std::numeric_limits<double>::min());
    triplets.emplace_back(e.i, e.j, w);
    triplets.emplace_back(e.j, e.i, w);
    degree[e.i] += w;
    degree[e.j] += w;
  }
  W.resize(g.n, g.n);
  W.setFromTriplets(triplets.begin(), triplets.end());
  return degree;
}

// Step 5b: the d_x smallest non-trivial eigenpairs of L_sym = I - D^-1/2 W D^-1/2. The trivial
// eigenvector u0 = D^1/2 1 (lambda = 0) is deflated exactly, so the solvers look for the wanted
// eigenpairs only. Returns the eigenvalues ascending and V = D^-1/2 U, one column each.
struct Spectrum {
  Eigen::VectorXd eigenvalues;
  Eigen::MatrixXd vectors;  // n x d_x
  Index iterations = 0;
};

Spectrum smallest_eigenpairs(const Eigen::SparseMatrix<double>& W, const Eigen::VectorXd& degree, const Options& o) {
  const Index n = W.rows();
  const Eigen::VectorXd inv_sqrt_deg = degree.cwiseSqrt().cwiseInverse();
  const Eigen::VectorXd u0 = degree.cwiseSqrt().normalized();
  const Index nev = o.d_x;
  const Index ncv = std::min<Index>(n, std::max<Index>(2 * nev + 1, 20));
  Eigen::VectorXd lambda;
  Eigen::MatrixXd U;
  Spectrum out;
  if (o.eigensolver == LaplacianEigenmaps::Eigensolver::ShiftInvert) {
    Eigen::SparseMatrix<double> Lsym = -(inv_sqrt_deg.asDiagonal() * W * inv_sqrt_deg.asDiagonal());
    Eigen::SparseMatrix<double> I(n, n);
    I.setIdentity();
    Lsym += I;
    ShiftInvertLdlt inner(Lsym);
    Deflated<ShiftInvertLdlt> op(inner, u0);
    // sigma slightly below the smallest eigenvalue 0: the shifted matrix is positive
    // definite and the wanted small eigenvalues map to well separated large ones.
    const double sigma = -1e-8;
    Spectra::SymEigsShiftSolver<Deflated<ShiftInvertLdlt>> eigs(op, nev, ncv, sigma);
    eigs.init();
    eigs.compute(Spectra::SortRule::LargestMagn, 1000, 1e-10, Spectra::SortRule::SmallestAlge);
    if (eigs.info() != Spectra::CompInfo::Successful)
      throw Error(where() + ": Spectra shift-invert eigensolver " + info_text(eigs.info()) +
                  "; try eigensolver = lanczos or a larger k");
    lambda = eigs.eigenvalues();
    U = eigs.eigenvectors();
    out.iterations = eigs.num_iterations();
  } else {
    const Eigen::SparseMatrix<double> M = inv_sqrt_deg.asDiagonal() * W * inv_sqrt_deg.asDiagonal();
    Spectra::SparseSymMatProd<double> inner(M);
    Deflated<Spectra::SparseSymMatProd<double>> op(inner, u0);
    Spectra::SymEigsSolver<Deflated<Spectra::SparseSymMatProd<double>>> eigs(
        op, nev, std::min<Index>(n, std::max<Index>(ncv, 4 * nev + 20)));
    eigs.init();
    eigs.compute(Spectra::SortRule::LargestAlge, 20000, 1e-10, Spectra::SortRule::LargestAlge);
    if (eigs.info() != Spectra::CompInfo::Successful)
      throw Error(where() + ": Spectra Lanczos eigensolver " + info_text(eigs.info()) +
                  " (clustered small eigenvalues); use eigensolver = shift_invert");
    lambda = 1.0 - eigs.eigenvalues().array();
    U = eigs.eigenvectors();
    out.iterations = eigs.num_iterations();
  }
  std::vector<Index> order(static_cast<std::size_t>(nev));
  std::iota(order.begin(), order.end(), Index{0});
  std::sort(order.begin(), order.end(), [&](Index a, Index b) { return lambda[a] < lambda[b]; });
  out.eigenvalues.resize(nev);
  out.vectors.resize(n, nev);
  for (Index c = 0; c < nev; ++c) {
    out.eigenvalues[c] = lambda[order[c]];
    out.vectors.col(c) = inv_sqrt_deg.cwiseProduct(U.col(order[c]));
  }
  return out;
}

// Step 6: every training row: graph rows directly, the others by heat-weighted kNN over the
// graph rows (weights relative to the nearest, so nothing underflows).
Eigen::MatrixXd embed_rows(const MatrixRef& Y, const Eigen::MatrixXd& P, const Rows& rows, const Eigen::MatrixXd& Vg,
                           int k, double t, std::ostringstream& report) {
  const Index n = P.rows(), d_x = Vg.cols();
  Eigen::MatrixXd X(Y.rows(), d_x);
  for (Index i = 0; i < n; ++i) X.row(rows.graph[i]) = Vg.row(i);
  if (rows.other.empty()) return X;
  Eigen::MatrixXd Q(static_cast<Index>(rows.other.size()), Y.cols());
  for (Index q = 0; q < Q.rows(); ++q) Q.row(q) = Y.row(rows.other[q]);
  const int ki = static_cast<int>(std::min<Index>(k, n));
  const Neighbours qn = knn(Q, P, ki, [](Index, Index) { return false; });
  for (Index q = 0; q < Q.rows(); ++q) {
    const double d0 = qn.d2[q * ki];
    Eigen::RowVectorXd acc = Eigen::RowVectorXd::Zero(d_x);
    double wsum = 0;
    for (int p = 0; p < ki; ++p) {
      const double w = std::exp(-(qn.d2[q * ki + p] - d0) / t);
      acc += w * Vg.row(qn.idx[q * ki + p]);
      wsum += w;
    }
    X.row(rows.other[q]) = acc / wsum;
  }
  report << "  " << rows.other.size() << " skipped rows interpolated from their " << ki << " nearest graph rows\n";
  return X;
}

// Step 7: unit_variance centres and scales each column (population variance over all rows);
// both normalisations give each column the sign that makes its largest |entry| positive.
void normalise(Eigen::MatrixXd& X, const Options& o) {
  const Index N = X.rows();
  for (Index c = 0; c < X.cols(); ++c) {
    auto col = X.col(c);
    if (o.normalisation == LaplacianEigenmaps::Normalisation::UnitVariance) {
      col.array() -= col.mean();
      const double sd = std::sqrt(col.squaredNorm() / static_cast<double>(N));
      if (!(sd > 0))
        throw Error(where() + ": latent column " + std::to_string(c) + " is constant; the graph is degenerate");
      col /= sd;
    }
    Index arg = 0;
    col.cwiseAbs().maxCoeff(&arg);
    if (col[arg] < 0) col = -col;
  }
}

}  // namespace

const OptionTable<LaplacianEigenmaps::Options>& LaplacianEigenmaps::options() {
  static const OptionTable<Options> table =
      OptionTable<Options>(kName)
          .integer("k", &Options::k,
                   "neighbours per graph row before union symmetrisation; raise when the graph falls apart",
                   "[1, 100000]")
          .real("t", &Options::t, "heat-kernel width in squared pose distance; 0 = auto (mean squared kNN distance)",
                "[0, )")
          .integer("d_x", &Options::d_x, "latent dimension (the paper: 2)", "[1, 1000]")
          .integer("temporal_exclusion", &Options::temporal_exclusion,
                   "rows of one recording within +-n frames are not neighbours (0 = the paper)", "[0, )")
          .integer("subsample", &Options::subsample,
                   "graph on every n-th frame per recording; other rows interpolated by heat-weighted kNN", "[1, )")
          .choice("connect", &Options::connect,
                  {{"join", Connect::Join}, {"bridge", Connect::Bridge}, {"grow", Connect::Grow}, {"error", Connect::Error}},
                  "disconnected graph: join (shortest edges between components), bridge (kNN across components), "
                  "grow (double k), error")
          .choice("normalisation", &Options::normalisation,
                  {{"unit_variance", Normalisation::UnitVariance}, {"degree", Normalisation::Degree}},
                  "unit_variance: zero-mean unit-variance columns; degree: v^T D v = 1; sign: largest |entry| > 0")
          .choice("eigensolver", &Options::eigensolver,
                  {{"shift_invert", Eigensolver::ShiftInvert}, {"lanczos", Eigensolver::Lanczos}},
                  "shift_invert (Spectra shift-invert, sparse LDL^T) or lanczos (Spectra products only)");
  return table;
}

LaplacianEigenmaps::LaplacianEigenmaps(const ParameterValues& values) : LaplacianEigenmaps(options().parse(values)) {}

// Integer options are parsed as the int they are stored in (get_int_as): a 64-bit check then
// a narrowing cast let subsample = 4294967296 through as 0, a division by zero.
LaplacianEigenmaps::LaplacianEigenmaps(Options o) : options_(o), d_x_(o.d_x) { options().validate(options_, where()); }

Eigen::MatrixXd LaplacianEigenmaps::fit_transform(const MatrixRef& Y, const std::vector<Index>& sequence_starts) {
  fitted_ = false;  // a fit that throws leaves no half-updated state behind
  const Options& o = options_;
  const Index N = Y.rows();
  if (Y.cols() < 1) throw Error(where() + ": fit_transform needs poses with at least one column, found 0");
  require_finite(Y, where(), "poses");
  require_sequence_starts(sequence_starts, N, where());

  const Rows rows = split_rows(N, sequence_starts, o);
  const Index n = static_cast<Index>(rows.graph.size());
  if (n < o.k + 1)
    throw Error(where() + ": k = " + std::to_string(o.k) + " needs at least " + std::to_string(o.k + 1) +
                " graph rows, found " + std::to_string(n) + " (N = " + std::to_string(N) +
                ", subsample = " + std::to_string(o.subsample) + ")");
  if (n < o.d_x + 3)
    throw Error(where() + ": d_x = " + std::to_string(o.d_x) + " needs at least " + std::to_string(o.d_x + 3) +
                " graph rows, found " + std::to_string(n));
  Eigen::MatrixXd P(n, Y.cols());
  for (Index i = 0; i < n; ++i) P.row(i) = Y.row(rows.graph[i]);
  const int excl = o.temporal_exclusion;
  auto excluded = [&](Index i, Index j) {
    if (i == j) return true;
    if (excl == 0) return false;
    const Index a = rows.graph[i], b = rows.graph[j];
    return rows.recording[a] == rows.recording[b] && std::abs(a - b) <= excl;
  };
  const std::map<std::string, std::string> named = options().print(o);
  std::ostringstream report;
  report << "laplacian_eigenmaps: N = " << N << " rows x " << Y.cols() << " dims, " << sequence_starts.size()
         << " recordings, graph on " << n << " rows (subsample " << o.subsample << ", temporal_exclusion " << excl
         << ")\n";

  Graph g = knn_graph(P, o, excluded, report);
  k_used_ = g.k;
  g.t = heat_width(g, o);
  t_used_ = g.t;
  report << "  kNN graph: k = " << g.k << ", " << g.edges.size() << " undirected edges after union, t = " << g.t
         << (o.t == 0.0 ? " (auto: mean squared kNN distance)" : " (given)") << "\n";
  if (g.sizes.size() > 1 && o.connect == Connect::Bridge) bridge_components(P, g, excluded, report);
  if (g.sizes.size() > 1) {
    if (o.connect == Connect::Error)
      throw Error(where() + ": the kNN graph has " + std::to_string(g.sizes.size()) + " components (sizes " +
                  sizes_text(g.sizes) + "); raise k, set temporal_exclusion/subsample, or connect = join|bridge|grow");
    join_components(P, g, excluded, report);
  } else if (g.t_bridge == 0) {
    report << "  graph is connected\n";
  }

  const Eigen::VectorXd degree = build_affinity(g, affinity_);
  const Spectrum spectrum = smallest_eigenpairs(affinity_, degree, o);
  eigenvalues_ = spectrum.eigenvalues;
  report << "  eigensolver " << named.at("eigensolver") << " (trivial eigenvector deflated): " << spectrum.iterations
         << " restarts, lambda =";
  for (Index c = 0; c < o.d_x; ++c) report << " " << eigenvalues_[c];
  report << "\n";

  Eigen::MatrixXd X = embed_rows(Y, P, rows, spectrum.vectors, g.k, g.t, report);
  normalise(X, o);
  report << "  normalisation " << named.at("normalisation") << " (sign: largest |entry| of each column positive)";

  embedding_ = X;
  graph_rows_ = rows.graph;
  report_ = report.str();
  fitted_ = true;
  return X;
}

void LaplacianEigenmaps::require_fitted(const char* what) const {
  if (!fitted_)
    throw Error(where() + ": " + what + " called before fit_transform() or load()");
}

const Eigen::MatrixXd& LaplacianEigenmaps::embedding() const {
  require_fitted("embedding()");
  return embedding_;
}
const Eigen::VectorXd& LaplacianEigenmaps::eigenvalues() const {
  require_fitted("eigenvalues()");
  return eigenvalues_;
}
double LaplacianEigenmaps::heat_t() const {
  require_fitted("heat_t()");
  return t_used_;
}
std::string LaplacianEigenmaps::fit_report() const {
  require_fitted("fit_report()");
  return report_;
}

void LaplacianEigenmaps::save(StateArchive& archive) const {
  require_fitted("save()");
  archive.plugin = kName;
  archive.state_version = kStateVersion;
  archive.put("embedding", embedding_);
  archive.put("eigenvalues", Eigen::MatrixXd(eigenvalues_));
  archive.put("t", t_used_);
  archive.put("k_used", k_used_);
  archive.put("report", report_);
}

void LaplacianEigenmaps::load(const StateArchive& archive) {
  archive.require_version(kName, kStateVersion);
  const Eigen::MatrixXd& X = archive.get_matrix("embedding");
  const Eigen::MatrixXd& ev = archive.get_matrix("eigenvalues");
  if (X.cols() != d_x_ || ev.rows() != d_x_ || ev.cols() != 1)
    throw Error(where() + ": saved embedding has " + std::to_string(X.cols()) +
                " columns but this instance has d_x = " + std::to_string(d_x_));
  embedding_ = X;
  eigenvalues_ = ev.col(0);
  t_used_ = archive.get_real("t");
  k_used_ = static_cast<int>(archive.get_int("k_used"));
  report_ = archive.get_string("report");
  affinity_.resize(0, 0);
  graph_rows_.clear();
  fitted_ = true;
}

}  // namespace manitrack::plugins
