// FNV-1a 64 of a string: the data side's seeds are derived from names with it (noise per
// recording, test order, dropout patterns), so a name gives the same draws on every platform.
#pragma once

#include <cstdint>
#include <string>

namespace manitrack::data::detail {

inline std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace manitrack::data::detail
