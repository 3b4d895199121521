// Synthetic regression data shaped like a latent space: used by the regression tests
// and by bench/regression (which adds this folder to its include path).
#pragma once

#include <cmath>
#include <random>

#include <Eigen/Core>

namespace manitrack::test {

// A noisy closed curve in 2-D (the shape a Laplacian-Eigenmaps embedding of a cyclic
// activity takes) with smooth targets of `d_out` dimensions: Z_j = sin((j%5+1) phi + j).
struct CurveData {
  Eigen::MatrixXd X, Z;
};

inline CurveData noisy_curve(Eigen::Index n, Eigen::Index d_out, double noise, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  CurveData data{Eigen::MatrixXd(n, 2), Eigen::MatrixXd(n, d_out)};
  const double pi = std::acos(-1.0);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double phi = 2 * pi * (static_cast<double>(i) + 0.5) / static_cast<double>(n);
    data.X(i, 0) = std::cos(phi) * (1 + 0.3 * std::cos(3 * phi)) + noise * normal(rng);
    data.X(i, 1) = std::sin(phi) * (1 + 0.3 * std::cos(3 * phi)) + noise * normal(rng);
    for (Eigen::Index j = 0; j < d_out; ++j)
      data.Z(i, j) = std::sin(static_cast<double>(j % 5 + 1) * phi + static_cast<double>(j)) +
                     0.05 * normal(rng);
  }
  return data;
}

}  // namespace manitrack::test
