// A regular grid over a box in 1 to 3 dimensions holding `width` float values per node,
// with multilinear interpolation. Used to tabulate a smooth batch function once (e.g. the
// numerator and denominator of a kernel regression) so that evaluating it at many query
// points costs 2^d row reads instead of a kernel sum.
//
// Layout: node-major, values()[node * width + column], node = i0*stride0 + i1*stride1 + i2
// (unused dimensions have one node). Floats: the interpolation error (O(spacing^2))
// dwarfs float rounding, and half the memory keeps more of the table in cache.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/sdk/error.hpp"

namespace manitrack::plugins {

class RegularGrid {
 public:
  static constexpr int kMaxDim = 3;

  struct Cell {
    Eigen::Index base = 0;          // flat index of the lower corner node
    std::array<double, kMaxDim> t{};  // position inside the cell, each in [0, 1)
  };

  RegularGrid() = default;

  // Covers [lo, hi] with nodes `spacing` apart (per dimension); when that needs more
  // than `max_nodes` nodes, every spacing grows by the same factor until it fits.
  // `who` prefixes error messages (the plugin's name).
  static RegularGrid covering(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                              Eigen::VectorXd spacing, Eigen::Index max_nodes, Eigen::Index width,
                              const std::string& who) {
    const auto dim = static_cast<int>(lo.size());
    if (dim < 1 || dim > kMaxDim || hi.size() != dim || spacing.size() != dim)
      throw Error(who + ": a regular grid needs 1 to 3 dimensions with matching box and spacing, found " +
                  std::to_string(dim));
    if (max_nodes < (Eigen::Index{1} << dim) || width < 1)
      throw Error(who + ": a regular grid needs at least 2^d nodes and one value column");
    RegularGrid g;
    g.dim_ = dim;
    g.width_ = width;
    auto count = [&] {
      double total = 1;
      for (int k = 0; k < dim; ++k) {
        if (!(spacing(k) > 0) || !(hi(k) >= lo(k)))
          throw Error(who + ": grid box or spacing is degenerate along dimension " + std::to_string(k));
        g.nodes_[k] = static_cast<Eigen::Index>(std::ceil((hi(k) - lo(k)) / spacing(k))) + 1;
        g.nodes_[k] = std::max<Eigen::Index>(g.nodes_[k], 2);
        total *= static_cast<double>(g.nodes_[k]);
      }
      return total;
    };
    const double cap = static_cast<double>(max_nodes);
    double total = count();
    if (total > cap) {
      spacing *= std::pow(total / cap, 1.0 / dim);
      while ((total = count()) > cap) spacing *= 1.01;  // rounding up of the node counts
    }
    for (int k = 0; k < dim; ++k) {
      g.lo_[k] = lo(k);
      g.spacing_[k] = spacing(k);
      g.inv_spacing_[k] = 1.0 / spacing(k);
    }
    g.stride_ = {g.nodes_[1] * g.nodes_[2], g.nodes_[2], 1};
    g.values_.assign(static_cast<std::size_t>(static_cast<Eigen::Index>(total) * width), 0.0f);
    return g;
  }

  int dim() const { return dim_; }
  Eigen::Index width() const { return width_; }
  Eigen::Index node_count() const { return nodes_[0] * nodes_[1] * nodes_[2]; }
  Eigen::Index nodes(int k) const { return nodes_[static_cast<std::size_t>(k)]; }
  Eigen::Index stride(int k) const { return stride_[static_cast<std::size_t>(k)]; }
  double lo(int k) const { return lo_[static_cast<std::size_t>(k)]; }
  double spacing(int k) const { return spacing_[static_cast<std::size_t>(k)]; }
  // Coordinate of node index i along dimension k.
  double coordinate(int k, Eigen::Index i) const { return lo(k) + static_cast<double>(i) * spacing(k); }
  // Positions of every node, node_count x dim, in the layout order (to tabulate a
  // batch function: values row n = f(positions row n)).
  Eigen::MatrixXd node_positions() const {
    Eigen::MatrixXd P(node_count(), dim_);
    for (Eigen::Index n = 0; n < P.rows(); ++n)
      for (int k = 0; k < dim_; ++k) P(n, k) = coordinate(k, (n / stride(k)) % nodes(k));
    return P;
  }
  std::vector<float>& values() { return values_; }
  const std::vector<float>& values() const { return values_; }

  // Finds the cell holding q (dim coordinates); false outside the grid (or NaN).
  bool locate(const double* q, Cell& cell) const {
    cell.base = 0;
    for (int k = 0; k < dim_; ++k) {
      const double u = (q[k] - lo_[k]) * inv_spacing_[k];
      const double i = std::floor(u);
      if (!(i >= 0 && i < static_cast<double>(nodes_[k] - 1))) return false;
      cell.base += static_cast<Eigen::Index>(i) * stride_[k];
      cell.t[k] = u - i;
    }
    return true;
  }

  // Multilinear interpolation of every column at `cell` into out (width doubles). With
  // zero_guard_column >= 0, returns false (out untouched) when any corner holds exactly
  // 0 in that column — e.g. a kernel-sum denominator that no data point reaches.
  bool interpolate(const Cell& cell, double* out, int zero_guard_column = -1) const {
    switch (dim_) {
      case 1: return interpolate_impl<1>(cell, out, zero_guard_column);
      case 2: return interpolate_impl<2>(cell, out, zero_guard_column);
      default: return interpolate_impl<3>(cell, out, zero_guard_column);
    }
  }

 private:
  template <int D>
  bool interpolate_impl(const Cell& cell, double* out, int guard) const {
    constexpr int corners = 1 << D;
    const float* row[corners];
    double w[corners];
    for (int c = 0; c < corners; ++c) {
      Eigen::Index node = cell.base;
      double wc = 1.0;
      for (int k = 0; k < D; ++k) {
        const bool upper = (c >> k) & 1;
        node += upper ? stride_[k] : 0;
        wc *= upper ? cell.t[k] : 1.0 - cell.t[k];
      }
      row[c] = values_.data() + node * width_;
      if (guard >= 0 && row[c][guard] == 0.0f) return false;
      w[c] = wc;
    }
    for (Eigen::Index col = 0; col < width_; ++col) {
      double s = 0.0;
      for (int c = 0; c < corners; ++c) s += w[c] * static_cast<double>(row[c][col]);
      out[col] = s;
    }
    return true;
  }

  int dim_ = 0;
  Eigen::Index width_ = 0;
  std::array<Eigen::Index, kMaxDim> nodes_{1, 1, 1};
  std::array<Eigen::Index, kMaxDim> stride_{0, 0, 0};
  std::array<double, kMaxDim> lo_{0, 0, 0};
  std::array<double, kMaxDim> spacing_{1, 1, 1};
  std::array<double, kMaxDim> inv_spacing_{1, 1, 1};
  std::vector<float> values_;
};

}  // namespace manitrack::plugins
