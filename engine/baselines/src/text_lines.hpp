// Lists of names stored in a model archive as one string, a name per line (the baselines'
// activities and sensor columns). Internal to engine/baselines.
#pragma once

#include <sstream>
#include <string>
#include <vector>

namespace manitrack::baselines {

inline std::string join_lines(const std::vector<std::string>& items) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) out += (i ? "\n" : "") + items[i];
  return out;
}

inline std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> out;
  if (text.empty()) return out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

}  // namespace manitrack::baselines
