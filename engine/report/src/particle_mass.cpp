#include "manitrack/report/particle_mass.hpp"

#include <cmath>
#include <cstdio>

#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::report {
namespace {

const engine::ParticleFilter& filter_of(const engine::Estimator& estimator) {
  const auto* compound = engine::estimator_as<engine::CompoundEstimator>(estimator);
  if (!compound || compound->filter().model().manifolds.size() != estimator.activities().size()) {
    throw Error("the particle mass per activity exists only for the compound tracker (one manifold per activity); "
                "this model's method is '" + estimator.method() + "'");
  }
  return compound->filter();
}

}  // namespace

ParticleMassRecorder::ParticleMassRecorder(const engine::Estimator& estimator) : estimator_(estimator) {
  filter_of(estimator);
  text_ = "frame";
  for (const std::string& a : estimator.activities()) text_ += "," + a;
  text_ += "\n";
}

void ParticleMassRecorder::add(long long frame) {
  const engine::ParticleFilter& f = filter_of(estimator_);
  const Eigen::VectorXd& logw = f.log_weights();
  const double top = logw.maxCoeff();
  const int m = static_cast<int>(estimator_.activities().size());
  Eigen::VectorXd mass(m);
  for (int a = 0; a < m; ++a) mass[a] = (logw.segment(f.block_start(a), f.block_size(a)).array() - top).exp().sum();
  const double total = mass.sum();
  text_ += std::to_string(frame);
  char buf[32];
  for (int a = 0; a < m; ++a) {
    std::snprintf(buf, sizeof buf, ",%.4f", total > 0 && std::isfinite(total) ? mass[a] / total : 1.0 / m);
    text_ += buf;
  }
  text_ += "\n";
}

std::string ParticleMassRecorder::csv() const { return text_; }

}  // namespace manitrack::report
