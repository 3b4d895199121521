// Input checks every plugin makes, worded once (header-only; nothing crosses the ABI).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>
#include <utility>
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

// The first pair (lower index first) of rows of `X` that are identical in every column, found by
// sorting the rows lexicographically (O(n log n) comparisons); {-1, -1} when all rows differ.
// Kernel methods refuse twins where they break them: leave-one-out bandwidths collapse towards 0,
// twin RBF centres make the Gram matrix singular.
inline std::pair<Eigen::Index, Eigen::Index> first_identical_rows(const Eigen::Ref<const Eigen::MatrixXd>& X) {
  std::vector<Eigen::Index> order(static_cast<std::size_t>(X.rows()));
  std::iota(order.begin(), order.end(), Eigen::Index{0});
  auto less = [&](Eigen::Index a, Eigen::Index b) {
    for (Eigen::Index k = 0; k < X.cols(); ++k)
      if (X(a, k) != X(b, k)) return X(a, k) < X(b, k);
    return false;
  };
  std::sort(order.begin(), order.end(), less);
  for (std::size_t i = 1; i < order.size(); ++i)
    if (!less(order[i - 1], order[i])) return {std::min(order[i - 1], order[i]), std::max(order[i - 1], order[i])};
  return {-1, -1};
}

}  // namespace manitrack
