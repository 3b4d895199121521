#include "manitrack/data/dropout.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <sstream>

#include "manitrack/sdk/error.hpp"
#include "fnv1a.hpp"

namespace manitrack::data {
namespace {

// splitmix64: portable, so a seed gives the same pattern with any standard library.
std::uint64_t mix(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

using detail::fnv1a;

std::string known(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

}  // namespace

std::vector<Dropout> parse_dropouts(const std::string& list, const std::vector<std::string>& sensor_names,
                                    std::uint64_t seed) {
  std::vector<Dropout> out;
  std::stringstream items(list);
  for (std::string item; std::getline(items, item, ',');) {
    const auto colon = item.find(':');
    const std::string kind = item.substr(0, colon);
    const std::string value = colon == std::string::npos ? std::string() : item.substr(colon + 1);
    const std::string where = "dropout item '" + item + "'";
    if (colon == std::string::npos || value.empty())
      throw Error(where + ": expected cells:P or sensor:NAME (NAME a sensor, A+B, or each).");
    if (kind == "cells") {
      char* end = nullptr;
      const double p = std::strtod(value.c_str(), &end);
      if (end == value.c_str() || *end != '\0' || !(p > 0.0 && p < 1.0))
        throw Error(where + ": the cell rate must be a number in (0, 1), found '" + value + "'.");
      Dropout d;
      char label[64];
      std::snprintf(label, sizeof label, "cells %g%%", 100.0 * p);
      d.label = label;
      d.cell_rate = p;
      d.seed = seed;
      out.push_back(d);
    } else if (kind == "sensor") {
      if (value == "each") {
        for (const auto& n : sensor_names) out.push_back(Dropout{"no " + n, 0.0, {n}, seed});
        continue;
      }
      Dropout d;
      d.seed = seed;
      std::stringstream names(value);
      for (std::string n; std::getline(names, n, '+');) {
        if (std::find(sensor_names.begin(), sensor_names.end(), n) == sensor_names.end())
          throw Error(where + ": no sensor '" + n + "' in the sensor set (" + known(sensor_names) + ").");
        if (std::find(d.sensors.begin(), d.sensors.end(), n) != d.sensors.end())
          throw Error(where + ": sensor '" + n + "' is named twice.");
        d.sensors.push_back(n);
      }
      if (d.sensors.empty()) throw Error(where + ": no sensor named.");
      d.label = "no " + value;
      out.push_back(d);
    } else {
      throw Error(where + ": unknown kind '" + kind + "' (expected cells or sensor).");
    }
  }
  for (std::size_t i = 0; i < out.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (out[i].label == out[j].label) throw Error("dropout list: '" + out[i].label + "' appears twice.");
  return out;
}

void apply_dropout(Eigen::Ref<Eigen::MatrixXd> sensors, const Dropout& dropout,
                   const std::vector<std::string>& sensor_names, int width, std::uint64_t sequence) {
  const Eigen::Index expected = static_cast<Eigen::Index>(sensor_names.size()) * width;
  if (sensors.cols() != expected)
    throw Error("apply_dropout: " + std::to_string(sensors.cols()) + " sensor columns, expected " +
                std::to_string(sensor_names.size()) + " sensors x " + std::to_string(width));
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  for (const auto& n : dropout.sensors) {
    const auto it = std::find(sensor_names.begin(), sensor_names.end(), n);
    if (it == sensor_names.end()) throw Error("apply_dropout: no sensor '" + n + "' (" + known(sensor_names) + ")");
    const Eigen::Index first = static_cast<Eigen::Index>(it - sensor_names.begin()) * width;
    sensors.middleCols(first, width).setConstant(kNaN);
  }
  if (dropout.cell_rate > 0) {
    // One stream per (seed, label, sequence); cells drawn frame by frame, column by column.
    std::uint64_t state = mix(dropout.seed ^ mix(fnv1a(dropout.label) ^ mix(sequence)));
    const double scale = 1.0 / 9007199254740992.0;  // 2^-53
    for (Eigen::Index t = 0; t < sensors.rows(); ++t)
      for (Eigen::Index c = 0; c < sensors.cols(); ++c) {
        state = mix(state);
        if (static_cast<double>(state >> 11) * scale < dropout.cell_rate) sensors(t, c) = kNaN;
      }
  }
}

}  // namespace manitrack::data
