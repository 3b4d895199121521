#include "motion_field/motion_field.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <boost/random/normal_distribution.hpp>
#include <nanoflann.hpp>

#include "manitrack/sdk/checks.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::plugins {
namespace {

std::string where() { return std::string("plugin '") + MotionField::kName + "'"; }
constexpr double kRadius = 3.0;  // kernel truncation, in bandwidths: weights below exp(-4.5) are dropped

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct Adaptor {
  const RowMatrix* points = nullptr;
  std::size_t kdtree_get_point_count() const { return static_cast<std::size_t>(points->rows()); }
  double kdtree_get_pt(std::size_t i, std::size_t d) const {
    return (*points)(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d));
  }
  template <class B>
  bool kdtree_get_bbox(B&) const {
    return false;
  }
};
using KdTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>, Adaptor, -1, std::size_t>;

// Kernel sums of the steps during the radius search (no neighbour list).
struct StepAccumulator {
  double radius2;
  const RowMatrix* steps;
  double* num;
  double den = 0;
  std::size_t count = 0;
  std::size_t size() const { return count; }
  bool full() const { return true; }
  double worstDist() const { return radius2; }
  bool addPoint(double d2, std::size_t i) {
    if (d2 >= radius2) return true;
    const double w = std::exp(-0.5 * d2);
    den += w;
    for (Eigen::Index c = 0; c < steps->cols(); ++c) num[c] += w * (*steps)(static_cast<Eigen::Index>(i), c);
    ++count;
    return true;
  }
};

}  // namespace

struct MotionField::Index {
  Adaptor adaptor;
  KdTree tree;
  explicit Index(const RowMatrix& p)
      : adaptor{&p}, tree(static_cast<int>(p.cols()), adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {}
};

const OptionTable<MotionField::Options>& MotionField::options() {
  static const OptionTable<Options> table =
      OptionTable<Options>(kName)
          .real("bandwidth_scale", &Options::bandwidth_scale,
                "multiplies Scott's-rule bandwidth of the velocity regression (> 0)", "(0, )")
          .real("gain", &Options::gain, "multiplies the learned velocity (0 = a random walk with the residual step)",
                "[0, )")
          .real("noise_scale", &Options::noise_scale, "multiplies the residual step covariance (> 0)", "(0, )");
  return table;
}

MotionField::MotionField(const ParameterValues& values) : MotionField(options().parse(values)) {}

MotionField::MotionField(Options o) : options_(o) { options().validate(options_, where()); }

MotionField::~MotionField() = default;

void MotionField::fit(const MatrixRef& X, const std::vector<Eigen::Index>& sequence_starts) {
  const Eigen::Index N = X.rows(), d = X.cols();
  if (d < 1) throw Error(where() + ": fit needs an embedding with at least one column, found 0");
  require_finite(X, where(), "latent points");
  require_sequence_starts(sequence_starts, N, where());
  // Consecutive pairs inside each recording.
  std::vector<Eigen::Index> from;
  for (std::size_t s = 0; s < sequence_starts.size(); ++s) {
    const Eigen::Index begin = sequence_starts[s];
    const Eigen::Index end = sequence_end(sequence_starts, s, N);
    for (Eigen::Index i = begin; i + 1 < end; ++i) from.push_back(i);
  }
  const Eigen::Index n = static_cast<Eigen::Index>(from.size());
  if (n < 2)
    throw Error(where() + ": fit needs at least 2 pairs of consecutive frames inside a recording, found " +
                std::to_string(n));
  RowMatrix x(n, d);
  steps_.resize(n, d);
  for (Eigen::Index k = 0; k < n; ++k) {
    x.row(k) = X.row(from[static_cast<std::size_t>(k)]);
    steps_.row(k) = X.row(from[static_cast<std::size_t>(k)] + 1) - X.row(from[static_cast<std::size_t>(k)]);
  }
  // Scott's rule per dimension on the step origins.
  const Eigen::RowVectorXd mean = x.colwise().mean();
  const Eigen::VectorXd sd = ((x.rowwise() - mean).colwise().squaredNorm() / static_cast<double>(n - 1)).cwiseSqrt().transpose();
  h_ = options_.bandwidth_scale * std::pow(static_cast<double>(n), -1.0 / (d + 4)) * sd;
  for (Eigen::Index c = 0; c < d; ++c)
    if (!(h_[c] > 0))
      throw Error(where() + ": latent column " + std::to_string(c) + " does not vary; no motion field can be learned");
  origins_ = x;
  points_ = origins_ * h_.cwiseInverse().asDiagonal();
  build_index();
  fitted_ = true;
  // Residual steps: what the field leaves unexplained.
  const Eigen::MatrixXd v = velocity(x);
  noise_var_ = (Eigen::MatrixXd(steps_) - v).colwise().squaredNorm().transpose() / static_cast<double>(n);
  noise_var_ = noise_var_.cwiseMax(1e-12 * noise_var_.maxCoeff() + std::numeric_limits<double>::min());
  noise_sd_ = (options_.noise_scale * noise_var_).cwiseSqrt();
}

void MotionField::build_index() {
  index_ = std::make_unique<Index>(points_);
  index_->tree.buildIndex();
}

void MotionField::velocity_at(const double* x, double* v) const {
  const Eigen::Index d = h_.size();
  double u[64];
  for (Eigen::Index c = 0; c < d; ++c) u[c] = x[c] / h_[c];
  std::fill(v, v + d, 0.0);
  StepAccumulator acc{kRadius * kRadius, &steps_, v};
  index_->tree.findNeighbors(acc, u, nanoflann::SearchParams(32, 0.0f, false));
  if (acc.count == 0) {  // off the manifold: the nearest training point's step
    std::size_t i = 0;
    double d2 = 0;
    index_->tree.knnSearch(u, 1, &i, &d2);
    for (Eigen::Index c = 0; c < d; ++c) v[c] = steps_(static_cast<Eigen::Index>(i), c);
    return;
  }
  for (Eigen::Index c = 0; c < d; ++c) v[c] /= acc.den;
}

Eigen::MatrixXd MotionField::velocity(const MatrixRef& points) const {
  require_fitted("velocity()");
  if (points.cols() != h_.size())
    throw Error(where() + ": velocity expects points of dimension " + std::to_string(h_.size()) + ", found " +
                std::to_string(points.cols()));
  Eigen::MatrixXd out(points.rows(), points.cols());
  Eigen::VectorXd x(points.cols()), v(points.cols());
  for (Eigen::Index r = 0; r < points.rows(); ++r) {
    x = points.row(r).transpose();
    velocity_at(x.data(), v.data());
    out.row(r) = v.transpose();
  }
  return out;
}

void MotionField::propagate(Rng& rng, Eigen::Ref<Eigen::MatrixXd> particles) const {
  require_fitted("propagate()");
  const Eigen::Index d = h_.size();
  if (particles.cols() != d)
    throw Error(where() + ": propagate expects particles of dimension " + std::to_string(d) + ", found " +
                std::to_string(particles.cols()));
  boost::random::normal_distribution<double> gauss(0.0, 1.0);
  double x[64], v[64];
  for (Eigen::Index r = 0; r < particles.rows(); ++r) {
    for (Eigen::Index c = 0; c < d; ++c) x[c] = particles(r, c);
    if (options_.gain > 0) velocity_at(x, v);
    for (Eigen::Index c = 0; c < d; ++c)
      particles(r, c) += (options_.gain > 0 ? options_.gain * v[c] : 0.0) + noise_sd_[c] * gauss(rng);
  }
}

Eigen::Index MotionField::dim() const {
  require_fitted("dim()");
  return h_.size();
}

void MotionField::require_fitted(const char* what) const {
  if (!fitted_) throw Error(where() + ": " + what + " called before fit() or load()");
}

void MotionField::save(StateArchive& archive) const {
  require_fitted("save()");
  archive.plugin = kName;
  archive.state_version = kStateVersion;
  archive.put("origins", origins_);
  archive.put("steps", Eigen::MatrixXd(steps_));
  archive.put("bandwidth", Eigen::MatrixXd(h_));
  archive.put("noise_variance", Eigen::MatrixXd(noise_var_));
}

void MotionField::load(const StateArchive& archive) {
  archive.require_version(kName, kStateVersion);
  const Eigen::MatrixXd& x = archive.get_matrix("origins");
  const Eigen::MatrixXd& s = archive.get_matrix("steps");
  const Eigen::MatrixXd& h = archive.get_matrix("bandwidth");
  const Eigen::MatrixXd& nv = archive.get_matrix("noise_variance");
  if (x.rows() < 1 || x.cols() < 1 || x.cols() > 64 || s.rows() != x.rows() || s.cols() != x.cols() ||
      h.rows() != x.cols() || h.cols() != 1 || nv.rows() != x.cols() || nv.cols() != 1 || !x.allFinite() ||
      !s.allFinite() || !(h.array() > 0).all() || !(nv.array() > 0).all() || !h.allFinite() || !nv.allFinite())
    throw Error(where() + ": the saved state's origins, steps, bandwidth and noise_variance disagree or are not "
                          "finite and positive; the model file is corrupt");
  h_ = h.col(0);
  origins_ = x;
  points_ = origins_ * h_.cwiseInverse().asDiagonal();
  steps_ = s;
  noise_var_ = nv.col(0);
  noise_sd_ = (options_.noise_scale * noise_var_).cwiseSqrt();
  build_index();
  fitted_ = true;
}

}  // namespace manitrack::plugins
