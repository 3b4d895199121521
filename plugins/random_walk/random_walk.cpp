#include "random_walk/random_walk.hpp"

#include <cmath>

#include <boost/random/normal_distribution.hpp>

#include "manitrack/sdk/checks.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::plugins {
namespace {

std::string where() { return std::string("plugin '") + RandomWalk::kName + "'"; }

}  // namespace

const OptionTable<RandomWalk::Options>& RandomWalk::options() {
  static const OptionTable<Options> table =
      OptionTable<Options>(kName)
          .choice("covariance", &Options::covariance,
                  {{"latent", Covariance::Latent}, {"consecutive", Covariance::Consecutive}},
                  "latent: variance of the whole embedding (the paper); consecutive: mean squared frame-to-frame step")
          .real("scale", &Options::scale, "multiplies the step covariance (> 0)", "(0, )");
  return table;
}

RandomWalk::RandomWalk(const ParameterValues& values) : RandomWalk(options().parse(values)) {}

RandomWalk::RandomWalk(Options o) : options_(o) { options().validate(options_, where()); }

void RandomWalk::fit(const MatrixRef& X, const std::vector<Eigen::Index>& sequence_starts) {
  const Eigen::Index N = X.rows(), d = X.cols();
  if (d < 1) throw Error(where() + ": fit needs an embedding with at least one column, found 0");
  if (N < 2) throw Error(where() + ": fit needs at least 2 latent points, found " + std::to_string(N));
  require_finite(X, where(), "latent points");
  require_sequence_starts(sequence_starts, N, where());

  Eigen::VectorXd var(d);
  if (options_.covariance == Covariance::Latent) {
    const Eigen::MatrixXd centred = X.rowwise() - X.colwise().mean();
    var = centred.colwise().squaredNorm().transpose() / static_cast<double>(N - 1);
  } else {
    var.setZero();
    Eigen::Index pairs = 0;
    for (std::size_t s = 0; s < sequence_starts.size(); ++s) {
      const Eigen::Index begin = sequence_starts[s];
      const Eigen::Index end = sequence_end(sequence_starts, s, N);
      if (end - begin < 2) continue;
      const auto block = X.middleRows(begin, end - begin);
      var += (block.bottomRows(end - begin - 1) - block.topRows(end - begin - 1)).colwise().squaredNorm().transpose();
      pairs += end - begin - 1;
    }
    if (pairs == 0)
      throw Error(where() + ": covariance = consecutive needs a recording of at least 2 frames; every one of the " +
                  std::to_string(sequence_starts.size()) + " recordings has 1 frame");
    var /= static_cast<double>(pairs);
  }
  for (Eigen::Index c = 0; c < d; ++c)
    if (!(var[c] > 0))
      throw Error(where() + ": latent column " + std::to_string(c) + " has zero " +
                  (options_.covariance == Covariance::Latent ? "variance" : "frame-to-frame step") +
                  ", so the random walk would not move along it; check the embedding");
  variance_ = options_.scale * var;
  stddev_ = variance_.cwiseSqrt();
  fitted_ = true;
}

void RandomWalk::propagate(Rng& rng, Eigen::Ref<Eigen::MatrixXd> particles) const {
  require_fitted("propagate()");
  if (particles.cols() != stddev_.size())
    throw Error(where() + ": propagate expects particles of dimension " + std::to_string(stddev_.size()) +
                ", found " + std::to_string(particles.cols()));
  // Boost.Random's ziggurat normal: a table lookup and one draw for most samples, against
  // the polar method's two draws, a log and a sqrt per pair (std::normal_distribution in
  // libstdc++); this loop runs for every particle of every frame.
  boost::random::normal_distribution<double> gauss(0.0, 1.0);
  const Eigen::Index d = stddev_.size();
  for (Eigen::Index r = 0; r < particles.rows(); ++r)
    for (Eigen::Index c = 0; c < d; ++c) particles(r, c) += stddev_[c] * gauss(rng);
}

Eigen::Index RandomWalk::dim() const {
  require_fitted("dim()");
  return variance_.size();
}

const Eigen::VectorXd& RandomWalk::step_variance() const {
  require_fitted("step_variance()");
  return variance_;
}

void RandomWalk::require_fitted(const char* what) const {
  if (!fitted_) throw Error(where() + ": " + what + " called before fit() or load()");
}

void RandomWalk::save(StateArchive& archive) const {
  require_fitted("save()");
  archive.plugin = kName;
  archive.state_version = kStateVersion;
  archive.put("step_variance", Eigen::MatrixXd(variance_));
}

void RandomWalk::load(const StateArchive& archive) {
  archive.require_version(kName, kStateVersion);
  const Eigen::MatrixXd& v = archive.get_matrix("step_variance");
  if (v.cols() != 1 || v.rows() < 1 || !(v.array() > 0).all())
    throw Error(where() + ": saved entry 'step_variance' must be a column of positive variances");
  variance_ = v.col(0);
  stddev_ = variance_.cwiseSqrt();
  fitted_ = true;
}

}  // namespace manitrack::plugins
