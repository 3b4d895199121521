// Shared helpers of the regression-plugin tests: synthetic data, temp files, running the
// Python oracles with /usr/bin/python3.
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/sdk/parameters.hpp"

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

// A fresh directory under the system temp dir, removed with the object.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() /
            ("manitrack_reg_" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

inline void write_csv(const std::string& path, const Eigen::MatrixXd& M) {
  std::ofstream out(path);
  out.precision(17);
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    for (Eigen::Index j = 0; j < M.cols(); ++j) out << (j ? "," : "") << M(i, j);
    out << "\n";
  }
}

inline std::vector<std::vector<double>> read_csv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::vector<double> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  return rows;
}

// Runs `/usr/bin/python3 tests/oracles/<script> args...`; returns the exit code. The
// oracle prints why it failed (e.g. statsmodels missing) on stderr.
inline int run_oracle(const std::string& script, const std::vector<std::string>& args) {
  std::string cmd = "/usr/bin/python3 '" + std::string(MANITRACK_SOURCE_DIR) + "/tests/oracles/" + script + "'";
  for (const auto& a : args) cmd += " '" + a + "'";
  return std::system(cmd.c_str());
}

inline std::map<std::string, std::string> defaults_of(const std::vector<ParameterSpec>& specs) {
  std::map<std::string, std::string> m;
  for (const auto& s : specs) m[s.name] = s.default_value;
  return m;
}

}  // namespace manitrack::test
