// Exact nearest-neighbour search over training sensor vectors, with missing values.
//
// The index holds N x d training points (rows; d = 12 for six pitch/roll sensors) in a
// nanoflann kd-tree, Euclidean distance. A query may have NaN entries (a sensor that
// dropped out): those coordinates are left out of the distance, i.e. the search runs in
// the subspace of the present coordinates. Each such subspace (bit mask of present
// coordinates) gets its own kd-tree over the projected training points, built the first
// time a query needs it and cached; a full query uses the tree built at construction.
// So every answer is exact, and a stream with occasional dropouts pays one tree build
// (~N log N, tens of milliseconds for N = 70,000) per distinct dropout pattern.
//
// Distances are plain Euclidean in the units of the observation (degrees for pitch/roll):
// no wrap-around at +-180 deg roll, as in the reference implementation docs/results.md section 1 quotes;
// the sensor mounting keeps the neutral pose far from that cut.
//
// Thread safety: const methods may be called concurrently (the tree cache is locked).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>

#include <Eigen/Core>

namespace manitrack::baselines {

class SensorIndex {
 public:
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  // `points`: N x d, all finite, 1 <= d <= 63 (a mask is one 64-bit word). Throws
  // manitrack::Error otherwise.
  explicit SensorIndex(RowMatrix points);
  ~SensorIndex();
  SensorIndex(const SensorIndex&) = delete;
  SensorIndex& operator=(const SensorIndex&) = delete;

  // Index of the training row nearest to `query` (d entries, NaN = missing) and, if asked,
  // its squared distance over the present coordinates. Returns -1 when every entry is NaN.
  Eigen::Index nearest(const double* query, double* squared_distance = nullptr) const;
  // The k nearest training rows over the present coordinates, nearest first: writes up to k
  // row indices and squared distances and returns how many (min(k, N); 0 when every entry of
  // `query` is NaN).
  std::size_t nearest_k(const double* query, std::size_t k, Eigen::Index* rows, double* squared_distances) const;
  // Batch form: one index per row of `queries` (m x d).
  Eigen::VectorXi nearest(const Eigen::Ref<const RowMatrix>& queries) const;

  const RowMatrix& points() const { return points_; }
  Eigen::Index dim() const { return points_.cols(); }
  // Number of kd-trees built so far (1 + distinct dropout patterns seen).
  std::size_t trees_built() const;

 private:
  struct Tree;
  const Tree& tree_for(std::uint64_t mask) const;

  RowMatrix points_;
  std::uint64_t full_mask_ = 0;
  mutable std::mutex mutex_;
  mutable std::map<std::uint64_t, std::unique_ptr<Tree>> trees_;
};

}  // namespace manitrack::baselines
