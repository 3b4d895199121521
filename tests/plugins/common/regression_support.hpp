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
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "curve_data.hpp"
#include "manitrack/sdk/parameters.hpp"

namespace manitrack::test {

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
