// Maps a String parameter onto an enum, with one error sentence for every plugin.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "manitrack/sdk/error.hpp"
#include "manitrack/sdk/parameters.hpp"

namespace manitrack::plugins {

// choice(values, "evaluation", {{"exact", E::Exact}, {"grid", E::Grid}}, "nadaraya_watson")
// returns the enum of the parameter's value, or throws "nadaraya_watson: evaluation must be
// exact or grid, found 'x' in <context>".
template <class Enum>
Enum choice(const ParameterValues& values, const std::string& key,
            const std::vector<std::pair<const char*, Enum>>& options, const std::string& plugin) {
  const std::string value = values.get_string(key);
  std::string list;
  for (std::size_t i = 0; i < options.size(); ++i) {
    if (value == options[i].first) return options[i].second;
    list += (i == 0 ? "" : (i + 1 == options.size() ? " or " : ", ")) + std::string(options[i].first);
  }
  throw Error(plugin + ": " + key + " must be " + list + ", found '" + value + "'" +
              (values.context().empty() ? std::string() : " in " + values.context()));
}

}  // namespace manitrack::plugins
