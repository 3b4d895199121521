// Input checks every plugin makes, worded once (header-only; nothing crosses the ABI).
#pragma once

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/sdk/error.hpp"

namespace manitrack {

// Throws "<who>: <what> must be finite, found nan at row 7, column 2" for the first entry
// (column by column) that is NaN or infinite.
inline void require_finite(const Eigen::Ref<const Eigen::MatrixXd>& m, const std::string& who, const std::string& what) {
  if (m.allFinite()) return;
  for (Eigen::Index c = 0; c < m.cols(); ++c)
    for (Eigen::Index r = 0; r < m.rows(); ++r)
      if (!std::isfinite(m(r, c))) {
        char value[32];
        std::snprintf(value, sizeof value, "%g", m(r, c));
        throw Error(who + ": " + what + " must be finite, found " + value + " at row " + std::to_string(r) +
                    ", column " + std::to_string(c));
      }
}

// The `sequence_starts` of Embedder::fit_transform and Dynamics::fit: begins with row 0, strictly
// increasing, every entry below `rows`. Throws naming `who` and the first bad entry.
inline void require_sequence_starts(const std::vector<Eigen::Index>& starts, Eigen::Index rows, const std::string& who) {
  if (starts.empty() || starts.front() != 0)
    throw Error(who + ": sequence_starts must begin with row 0 (one entry per recording)");
  for (std::size_t s = 1; s < starts.size(); ++s)
    if (starts[s] <= starts[s - 1] || starts[s] >= rows)
      throw Error(who + ": sequence_starts must be strictly increasing row indices below N = " + std::to_string(rows) +
                  ", entry " + std::to_string(s) + " is " + std::to_string(starts[s]));
}

// One past the last row of recording `s` (the next start, or `rows`).
inline Eigen::Index sequence_end(const std::vector<Eigen::Index>& starts, std::size_t s, Eigen::Index rows) {
  return s + 1 < starts.size() ? starts[s + 1] : rows;
}

}  // namespace manitrack
