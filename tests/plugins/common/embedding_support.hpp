// Small helpers shared by the embedding plugin tests.
#pragma once

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include <Eigen/Core>

#include "manitrack/sdk/parameters.hpp"

namespace test_support {

// Resolved parameters of a plugin class with some values overridden.
template <class Plugin>
manitrack::ParameterValues params(const std::map<std::string, std::string>& given = {}) {
  return manitrack::resolve_parameters(Plugin::parameters(), given, "[test]");
}

inline double correlation(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const Eigen::ArrayXd x = a.array() - a.mean(), y = b.array() - b.mean();
  return (x * y).sum() / std::sqrt((x * x).sum() * (y * y).sum());
}

// An open smooth curve (parameter s in [0, 1]) embedded in `dims` dimensions by random
// sinusoids, plus Gaussian noise: a stand-in for a short motion that does not repeat.
inline Eigen::MatrixXd noisy_curve(Eigen::Index n, Eigen::Index dims, double noise, unsigned seed,
                                   Eigen::VectorXd* s_out = nullptr) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::MatrixXd freq(dims, 1), phase(dims, 1);
  for (Eigen::Index d = 0; d < dims; ++d) { freq(d) = 0.5 + 1.5 * u(rng); phase(d) = 6.283 * u(rng); }
  Eigen::VectorXd s(n);
  Eigen::MatrixXd Y(n, dims);
  for (Eigen::Index i = 0; i < n; ++i) {
    s[i] = static_cast<double>(i) / static_cast<double>(n - 1);
    for (Eigen::Index d = 0; d < dims; ++d) Y(i, d) = std::sin(3.0 * freq(d) * s[i] + phase(d)) + noise * g(rng);
  }
  if (s_out) *s_out = s;
  return Y;
}

// A fresh path in the temporary directory, unique per process.
inline std::filesystem::path temp_path(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("manitrack_" + std::to_string(::getpid()) + "_" + name);
}

inline Eigen::MatrixXd read_matrix(const std::filesystem::path& path, Eigen::Index cols) {
  std::ifstream in(path);
  std::vector<double> v;
  double x;
  while (in >> x) v.push_back(x);
  const Eigen::Index rows = static_cast<Eigen::Index>(v.size()) / cols;
  Eigen::MatrixXd M(rows, cols);
  for (Eigen::Index r = 0; r < rows; ++r)
    for (Eigen::Index c = 0; c < cols; ++c) M(r, c) = v[static_cast<std::size_t>(r * cols + c)];
  return M;
}

// Runs an oracle script of tests/oracles with /usr/bin/python3; returns the exit status.
inline int run_oracle(const std::string& script, const std::string& args) {
  const std::string cmd = std::string("/usr/bin/python3 ") + MANITRACK_SOURCE_DIR + "/tests/oracles/" + script +
                          " " + args;
  return std::system(cmd.c_str());
}

}  // namespace test_support
