// Latent-space test data shaped like Laplacian Eigenmaps embeddings of periodic motion:
// a noisy ring (one cycle per stride) with a denser arc and a short spur, scaled to
// roughly unit variance per column, plus helpers shared by the density tests.
#pragma once

#include <cmath>
#include <fstream>
#include <random>

#include <Eigen/Core>

#include "embedding_support.hpp"

namespace density_data {

inline Eigen::MatrixXd ring(Eigen::Index n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::MatrixXd X(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (u(rng) < 0.1) {  // spur: a short excursion (e.g. a turn) off the cycle
      const double s = u(rng);
      X(i, 0) = 1.4 + 0.8 * s + 0.05 * g(rng);
      X(i, 1) = 0.3 * s + 0.05 * g(rng);
    } else {
      double a = 6.283185307179586 * u(rng);
      if (u(rng) < 0.3) a *= 0.25;  // denser arc (slow part of the motion)
      const double r = 1.4 + 0.08 * g(rng);
      X(i, 0) = r * std::cos(a);
      X(i, 1) = 0.8 * r * std::sin(a);
    }
  }
  return X;
}

inline void write_matrix(const std::filesystem::path& path, const Eigen::MatrixXd& M) {
  std::ofstream f(path);
  f.precision(17);
  for (Eigen::Index r = 0; r < M.rows(); ++r) {
    for (Eigen::Index c = 0; c < M.cols(); ++c) f << (c ? " " : "") << M(r, c);
    f << "\n";
  }
}

}  // namespace density_data
