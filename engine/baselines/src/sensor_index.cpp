#include "manitrack/baselines/sensor_index.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <nanoflann.hpp>

#include "manitrack/sdk/error.hpp"

namespace manitrack::baselines {

// One kd-tree over the training points projected onto the coordinates of `mask`.
struct SensorIndex::Tree {
  // nanoflann dataset adaptor over a row-major matrix (rows contiguous, as the tree reads them).
  struct Adaptor {
    const RowMatrix* points = nullptr;
    std::size_t kdtree_get_point_count() const { return static_cast<std::size_t>(points->rows()); }
    double kdtree_get_pt(std::size_t row, std::size_t dim) const {
      return (*points)(static_cast<Eigen::Index>(row), static_cast<Eigen::Index>(dim));
    }
    template <class BoundingBox>
    bool kdtree_get_bbox(BoundingBox&) const {
      return false;
    }
  };
  using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>, Adaptor,
                                                     -1, std::size_t>;

  Tree(const RowMatrix& all, std::uint64_t mask) {
    for (Eigen::Index d = 0; d < all.cols(); ++d)
      if (mask >> d & 1u) columns.push_back(d);
    if (columns.size() == static_cast<std::size_t>(all.cols())) {
      adaptor.points = &all;  // full mask: no copy
    } else {
      projected.resize(all.rows(), static_cast<Eigen::Index>(columns.size()));
      for (std::size_t c = 0; c < columns.size(); ++c) projected.col(c) = all.col(columns[c]);
      adaptor.points = &projected;
    }
    tree = std::make_unique<KdTree>(columns.size(), adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  }

  std::vector<Eigen::Index> columns;  // present coordinates, ascending
  RowMatrix projected;                // empty for the full mask
  Adaptor adaptor;
  std::unique_ptr<KdTree> tree;
};

SensorIndex::SensorIndex(RowMatrix points) : points_(std::move(points)) {
  if (points_.rows() == 0 || points_.cols() == 0 || points_.cols() > 63)
    throw Error("nearest-neighbour index: expected at least one training point with 1..63 coordinates, found " +
                std::to_string(points_.rows()) + " x " + std::to_string(points_.cols()) + ".");
  if (!points_.allFinite())
    throw Error("nearest-neighbour index: training points must be finite (rows with missing sensor values are "
                "dropped before indexing).");
  full_mask_ = (std::uint64_t{1} << points_.cols()) - 1;
  full_tree_ = std::make_shared<const Tree>(points_, full_mask_);
  const std::size_t bytes_per_tree = static_cast<std::size_t>(points_.rows()) *
                                     static_cast<std::size_t>(points_.cols()) * sizeof(double);
  max_trees_ = std::max<std::size_t>(4, kCacheBytes / std::max<std::size_t>(1, bytes_per_tree));
}

SensorIndex::~SensorIndex() = default;

std::size_t SensorIndex::trees_built() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return built_;
}

std::size_t SensorIndex::trees_cached() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return 1 + trees_.size();
}

std::shared_ptr<const SensorIndex::Tree> SensorIndex::tree_for(std::uint64_t mask) const {
  if (mask == full_mask_) return full_tree_;
  std::lock_guard<std::mutex> lock(mutex_);
  ++clock_;
  auto it = trees_.find(mask);
  if (it != trees_.end()) {
    it->second.second = clock_;
    return it->second.first;  // shared: an eviction by another thread cannot free it under us
  }
  if (seen_.size() >= kMaxPatterns) seen_.clear();
  if (++seen_[mask] < kBuildAfter) return nullptr;
  seen_.erase(mask);
  if (trees_.size() >= max_trees_) {
    auto oldest = trees_.begin();
    for (auto t = trees_.begin(); t != trees_.end(); ++t)
      if (t->second.second < oldest->second.second) oldest = t;
    trees_.erase(oldest);
  }
  auto tree = std::make_shared<const Tree>(points_, mask);
  ++built_;
  trees_.emplace(mask, std::make_pair(tree, clock_));
  return tree;
}

std::size_t SensorIndex::scan(const double* query, std::uint64_t mask, std::size_t k, Eigen::Index* rows,
                              double* squared_distances) const {
  Eigen::Index columns[64];
  int present = 0;
  for (Eigen::Index d = 0; d < points_.cols(); ++d)
    if (mask >> d & 1u) columns[present++] = d;
  const Eigen::Index n = points_.rows();
  // Reused per thread: a stream with random dropouts scans on most frames (const, so no member).
  thread_local std::vector<std::pair<double, Eigen::Index>> all;
  all.resize(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    const double* row = points_.row(i).data();
    double d2 = 0;
    for (int k = 0; k < present; ++k) {
      const double e = row[columns[k]] - query[columns[k]];
      d2 += e * e;
    }
    all[static_cast<std::size_t>(i)] = {d2, i};
  }
  k = std::min<std::size_t>(k, all.size());
  std::partial_sort(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(k), all.end());
  for (std::size_t i = 0; i < k; ++i) {
    rows[i] = all[i].second;
    if (squared_distances) squared_distances[i] = all[i].first;
  }
  return k;
}

Eigen::Index SensorIndex::nearest(const double* query, double* squared_distance) const {
  Eigen::Index row = -1;
  double distance = std::nan("");
  nearest_k(query, 1, &row, &distance);
  if (squared_distance) *squared_distance = distance;
  return row;
}

std::size_t SensorIndex::nearest_k(const double* query, std::size_t k, Eigen::Index* rows,
                                   double* squared_distances) const {
  std::uint64_t mask = 0;
  for (Eigen::Index d = 0; d < points_.cols(); ++d)
    if (!std::isnan(query[d])) mask |= std::uint64_t{1} << d;
  k = std::min<std::size_t>(k, static_cast<std::size_t>(points_.rows()));
  if (mask == 0 || k == 0) return 0;
  const std::shared_ptr<const Tree> tree = tree_for(mask);
  if (!tree) return scan(query, mask, k, rows, squared_distances);
  double projected[64];
  const double* point = query;
  if (mask != full_mask_) {
    for (std::size_t c = 0; c < tree->columns.size(); ++c) projected[c] = query[tree->columns[c]];
    point = projected;
  }
  std::vector<std::size_t> index(k);
  std::vector<double> distance(k);
  const std::size_t found = tree->tree->knnSearch(point, k, index.data(), distance.data());
  for (std::size_t i = 0; i < found; ++i) {
    rows[i] = static_cast<Eigen::Index>(index[i]);
    if (squared_distances) squared_distances[i] = distance[i];
  }
  return found;
}

Eigen::VectorXi SensorIndex::nearest(const Eigen::Ref<const RowMatrix>& queries) const {
  if (queries.cols() != points_.cols())
    throw Error("nearest-neighbour index: queries have " + std::to_string(queries.cols()) +
                " coordinates, the training points " + std::to_string(points_.cols()) + ".");
  Eigen::VectorXi out(queries.rows());
  for (Eigen::Index i = 0; i < queries.rows(); ++i)
    out[i] = static_cast<int>(nearest(queries.row(i).data()));
  return out;
}

}  // namespace manitrack::baselines
