// Hand-made components with known behaviour, so the filter's tests do not depend on how well a
// learnt plugin fits: linear maps, a Gaussian prior, a Gaussian random walk.
#pragma once

#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/engine/compound_model.hpp"
#include "manitrack/sdk/plugin.hpp"

namespace synthetic {

using namespace manitrack;

// f(x) = x A + b, fixed (fit does nothing).
class LinearMap final : public Regressor {
 public:
  LinearMap(Eigen::MatrixXd a, Eigen::RowVectorXd b) : a_(std::move(a)), b_(std::move(b)) {}
  void fit(const MatrixRef&, const MatrixRef&) override {}
  void predict(const MatrixRef& xq, Eigen::Ref<Eigen::MatrixXd> out) const override {
    out.noalias() = xq * a_;
    out.rowwise() += b_;
  }
  Eigen::Index input_dim() const override { return a_.rows(); }
  Eigen::Index output_dim() const override { return a_.cols(); }
  void save(StateArchive& ar) const override {
    ar.plugin = "linear_map";
    ar.put("a", a_);
  }
  void load(const StateArchive&) override {}
  using Regressor::predict;

 private:
  Eigen::MatrixXd a_;
  Eigen::RowVectorXd b_;
};

class GaussianPrior final : public Prior {
 public:
  GaussianPrior(Eigen::RowVectorXd mean, Eigen::RowVectorXd sd) : mean_(std::move(mean)), sd_(std::move(sd)) {}
  void fit(const MatrixRef&) override {}
  void log_density(const MatrixRef& xq, Eigen::Ref<Eigen::VectorXd> out) const override {
    const double norm = -(sd_.array().log().sum() + 0.5 * mean_.size() * std::log(2 * M_PI));
    for (Eigen::Index i = 0; i < xq.rows(); ++i) {
      out[i] = norm - 0.5 * ((xq.row(i) - mean_).array() / sd_.array()).square().sum();
    }
  }
  void sample(Rng& rng, Eigen::Ref<Eigen::MatrixXd> out) const override {
    std::normal_distribution<double> n(0, 1);
    for (Eigen::Index i = 0; i < out.rows(); ++i)
      for (Eigen::Index j = 0; j < out.cols(); ++j) out(i, j) = mean_[j] + sd_[j] * n(rng);
  }
  Eigen::Index dim() const override { return mean_.size(); }
  void save(StateArchive& ar) const override { ar.plugin = "gaussian_prior"; }
  void load(const StateArchive&) override {}
  using Prior::log_density;

 private:
  Eigen::RowVectorXd mean_, sd_;
};

class RandomWalk final : public Dynamics {
 public:
  RandomWalk(Eigen::Index d, double sd) : d_(d), sd_(sd) {}
  void fit(const MatrixRef&, const std::vector<Eigen::Index>&) override {}
  void propagate(Rng& rng, Eigen::Ref<Eigen::MatrixXd> x) const override {
    std::normal_distribution<double> n(0, sd_);
    for (Eigen::Index i = 0; i < x.rows(); ++i)
      for (Eigen::Index j = 0; j < x.cols(); ++j) x(i, j) += n(rng);
  }
  Eigen::Index dim() const override { return d_; }
  void save(StateArchive& ar) const override { ar.plugin = "random_walk_double"; }
  void load(const StateArchive&) override {}

 private:
  Eigen::Index d_;
  double sd_;
};

// Two activities on 1-D manifolds x in [0, 1] that meet at the standing pose x = 0:
//   activity 0 "left":  y = (x, 0),  s = (x, 0)
//   activity 1 "right": y = (0, x),  s = (0, x)
// Sensors are observed with noise `sensor_sd`. The prior is N(0.5, 0.35²), the walk step 0.05.
inline std::shared_ptr<engine::CompoundModel> two_activity_model(double sensor_sd = 0.05) {
  auto model = std::make_shared<engine::CompoundModel>();
  model->activities = {"left", "right"};
  model->pose_dim = 2;
  model->sensor_dim = 2;
  model->sensor_columns = {"a.pitch", "a.roll"};
  model->standing_pose = Eigen::Vector2d::Zero();
  for (int m = 0; m < 2; ++m) {
    engine::ActivityModel a;
    a.name = model->activities[m];
    a.latent_dim = 1;
    a.frames = 100;
    Eigen::MatrixXd map = Eigen::MatrixXd::Zero(1, 2);
    map(0, m) = 1.0;
    a.pose_regressor = std::make_shared<LinearMap>(map, Eigen::RowVector2d::Zero());
    a.sensor_regressor = std::make_shared<LinearMap>(map, Eigen::RowVector2d::Zero());
    a.prior = std::make_shared<GaussianPrior>(Eigen::RowVectorXd::Constant(1, 0.5), Eigen::RowVectorXd::Constant(1, 0.35));
    a.dynamics = std::make_shared<RandomWalk>(1, 0.05);
    a.var_x = Eigen::VectorXd::Constant(1, 0.1);
    a.var_y = Eigen::Vector2d::Constant(0.1);
    a.var_s_data = Eigen::Vector2d::Constant(0.1);
    a.var_s_residual = Eigen::Vector2d::Constant(sensor_sd * sensor_sd);
    model->manifolds.push_back(std::move(a));
  }
  return model;
}

// A smooth nonlinear map for tabulation tests: y_j = x_p(j) + 0.4 sin(2 x_p(j)) + 0.2 x_0 x_1 x_2,
// p a permutation of the d inputs (d outputs), so that interpolating a table of it has an error.
class SmoothMap final : public Regressor {
 public:
  explicit SmoothMap(std::vector<int> permutation) : p_(std::move(permutation)) {}
  void fit(const MatrixRef&, const MatrixRef&) override {}
  void predict(const MatrixRef& xq, Eigen::Ref<Eigen::MatrixXd> out) const override {
    for (Eigen::Index i = 0; i < xq.rows(); ++i) {
      const double cross = 0.2 * xq.row(i).prod();
      for (std::size_t j = 0; j < p_.size(); ++j) {
        const double x = xq(i, p_[j]);
        out(i, static_cast<Eigen::Index>(j)) = x + 0.4 * std::sin(2 * x) + cross;
      }
    }
  }
  Eigen::Index input_dim() const override { return static_cast<Eigen::Index>(p_.size()); }
  Eigen::Index output_dim() const override { return static_cast<Eigen::Index>(p_.size()); }
  void save(StateArchive& ar) const override { ar.plugin = "smooth_map"; }
  void load(const StateArchive&) override {}
  using Regressor::predict;

 private:
  std::vector<int> p_;
};

// Two activities on 3-D manifolds x in about [-1, 1]^3, standing pose y0 = 0 = f(0) for both:
//   activity 0: y = SmoothMap(0, 1, 2)(x), s = (x, 0);  activity 1: y = SmoothMap(2, 0, 1)(x), s = (0, x)
// (6 sensor values: with 3 an invertible linear sensor map of each would explain every observation).
// The training embedding (latent_train, which sets the switch_grid box) is 400 points drawn
// from the prior N(0, 0.45²) per dimension; the walk step is 0.05.
inline std::shared_ptr<engine::CompoundModel> three_d_model(double sensor_sd = 0.05) {
  auto model = std::make_shared<engine::CompoundModel>();
  model->activities = {"a", "b"};
  model->pose_dim = 3;
  model->sensor_dim = 6;
  model->sensor_columns = {"a.pitch", "a.roll", "b.pitch", "b.roll", "c.pitch", "c.roll"};
  model->standing_pose = Eigen::Vector3d::Zero();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0, 0.45);
  for (int m = 0; m < 2; ++m) {
    engine::ActivityModel a;
    a.name = model->activities[m];
    a.latent_dim = 3;
    a.frames = 400;
    a.pose_regressor = std::make_shared<SmoothMap>(m == 0 ? std::vector<int>{0, 1, 2} : std::vector<int>{2, 0, 1});
    Eigen::MatrixXd map = Eigen::MatrixXd::Zero(3, 6);
    map.block(0, 3 * m, 3, 3).setIdentity();
    a.sensor_regressor = std::make_shared<LinearMap>(map, Eigen::RowVectorXd::Zero(6));
    a.prior = std::make_shared<GaussianPrior>(Eigen::RowVectorXd::Zero(3), Eigen::RowVectorXd::Constant(3, 0.45));
    a.dynamics = std::make_shared<RandomWalk>(3, 0.05);
    a.latent_train.resize(400, 3);
    for (Eigen::Index i = 0; i < a.latent_train.size(); ++i) a.latent_train.data()[i] = n(rng);
    a.var_x = Eigen::VectorXd::Constant(3, 0.2);
    a.var_y = Eigen::Vector3d::Constant(0.1);
    a.var_s_data = Eigen::VectorXd::Constant(6, 0.2);
    a.var_s_residual = Eigen::VectorXd::Constant(6, sensor_sd * sensor_sd);
    model->manifolds.push_back(std::move(a));
  }
  return model;
}

// The test sequence: frames [0, half) activity 0 with x = sin(pi t / half), then frames
// [half, 2 half) activity 1 likewise; the switch happens at the standing pose.
struct Sequence {
  Eigen::MatrixXd s;       // noisy sensors
  Eigen::MatrixXd y;       // true poses
  std::vector<int> activity;
};
inline Sequence two_activity_sequence(int half, double sensor_sd, std::uint64_t seed) {
  Sequence q;
  q.s.resize(2 * half, 2);
  q.y.resize(2 * half, 2);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, sensor_sd);
  for (int t = 0; t < 2 * half; ++t) {
    const int a = t < half ? 0 : 1;
    const double x = std::sin(M_PI * (t % half) / half);
    q.y.row(t).setZero();
    q.y(t, a) = x;
    q.s.row(t) = q.y.row(t);
    q.s(t, 0) += noise(rng);
    q.s(t, 1) += noise(rng);
    q.activity.push_back(a);
  }
  return q;
}

// For three_d_model: frames [0, half) activity 0 along x = sin(pi t / half) (0.8, -0.5, 0.6), then
// activity 1 likewise (both start and end at the standing pose x = 0).
inline Sequence three_d_sequence(int half, double sensor_sd, std::uint64_t seed) {
  Sequence q;
  q.s.resize(2 * half, 6);
  q.y.resize(2 * half, 3);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, sensor_sd);
  const Eigen::RowVector3d direction(0.8, -0.5, 0.6);
  for (int t = 0; t < 2 * half; ++t) {
    const int a = t < half ? 0 : 1;
    const Eigen::RowVector3d x = std::sin(M_PI * (t % half) / half) * direction;
    Eigen::MatrixXd y(1, 3);
    SmoothMap(a == 0 ? std::vector<int>{0, 1, 2} : std::vector<int>{2, 0, 1}).predict(x, y);
    q.y.row(t) = y.row(0);
    q.s.row(t).setZero();
    q.s.block(t, 3 * a, 1, 3) = x;
    for (int j = 0; j < 6; ++j) q.s(t, j) += noise(rng);
    q.activity.push_back(a);
  }
  return q;
}

}  // namespace synthetic
