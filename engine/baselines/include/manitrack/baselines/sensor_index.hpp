// Exact nearest-neighbour search over training sensor vectors, with missing values.
//
// The index holds N x d training points (rows; d = 12 for six pitch/roll sensors) in a
// nanoflann kd-tree, Euclidean distance. A query may have NaN entries (a sensor that
// dropped out): those coordinates are left out of the distance, i.e. the search runs in
// the subspace of the present coordinates. Each such subspace (bit mask of present
// coordinates) gets its own kd-tree over the projected training points, built the first
// once the pattern has been asked for kBuildAfter times, and cached; a full query uses the tree
// built at construction. A pattern seen fewer times is answered by an exact scan over all N
// rows (~1 ms for N = 55,000 and d = 36, where a tree build costs tens of milliseconds). The
// cache is bounded: at most kCacheBytes of projected copies (and at least 4 trees), least
// recently used first out, and the pattern counts are forgotten past kMaxPatterns. So every
// answer is exact, memory stays bounded however many patterns a stream has (random cell
// dropouts in a 36-D history feature make nearly every frame's pattern new: unbounded, that
// cache took 21 GB), and a stream with a few recurring patterns pays one build for each.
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
  // Number of kd-trees built so far (1 + dropout-pattern trees, counting evicted ones), and held now.
  std::size_t trees_built() const;
  std::size_t trees_cached() const;

  static constexpr int kBuildAfter = 4;                          // queries of a pattern before its tree
  static constexpr std::size_t kCacheBytes = std::size_t{256} << 20;  // projected copies, all trees
  static constexpr std::size_t kMaxPatterns = 65536;             // pattern counts remembered

 private:
  struct Tree;
  // The tree for `mask`, or null when the pattern is answered by a scan (not seen often enough).
  std::shared_ptr<const Tree> tree_for(std::uint64_t mask) const;
  // Exact k nearest over the coordinates of `mask` by scanning every row (nearest first, ties by row).
  std::size_t scan(const double* query, std::uint64_t mask, std::size_t k, Eigen::Index* rows,
                   double* squared_distances) const;

  RowMatrix points_;
  std::uint64_t full_mask_ = 0;
  std::shared_ptr<const Tree> full_tree_;
  std::size_t max_trees_ = 4;  // partial-pattern trees held at once (from kCacheBytes)
  mutable std::mutex mutex_;
  mutable std::map<std::uint64_t, std::pair<std::shared_ptr<const Tree>, std::uint64_t>> trees_;  // tree, last use
  mutable std::map<std::uint64_t, int> seen_;  // queries per pattern without a tree yet
  mutable std::uint64_t clock_ = 0;
  mutable std::size_t built_ = 1;
};

}  // namespace manitrack::baselines
