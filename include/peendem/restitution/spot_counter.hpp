// peendem/restitution/spot_counter.hpp: how many earlier impacts hit near a point of the
// target surface (the paper's "region of influence", sec. 1 and 4). SI units (m).
//
// Impacts are points in 2-D coordinates of the target plane (TargetPlaneCoordinates maps 3-D
// points there). An earlier impact counts if its centre lies within the influence radius r
// (distance <= r) of the new one; the paper takes r = one shot diameter, 0.58e-3 m, and notes
// that the true region depends on speed, angle and shot size. The points live in a hash grid
// of cell size r, so a query reads the 3 x 3 cells around its own: O(1) amortised while the
// number of impacts per cell stays bounded (the count itself is O(impacts within ~r)).
// A cell keeps its points' two coordinates in two arrays, read in xsimd batches by the count.
// The cells come in tiles of 16 x 16, found by hashing: a query usually reads one tile, found
// once, where a hash per cell cost nine lookups (each a division by the table's prime size).
// Cell indices are wrapped to 32 bits per axis: far-apart cells may share a bucket, which
// costs time but never correctness, since every candidate's distance is checked.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>
#include <xsimd/xsimd.hpp>

#include "peendem/core/detail/batch_scan.hpp"
#include "peendem/core/error.hpp"

namespace peendem {

/// Orthonormal 2-D coordinates in a plane: x along in_plane_x (projected into the plane),
/// y = normal x x, so (x, y, normal) is right-handed. Default: the z = 0 plane, (x, y).
template <class T = double>
class TargetPlaneCoordinates {
public:
  using Vector2 = Eigen::Matrix<T, 2, 1>;
  using Vector3 = Eigen::Matrix<T, 3, 1>;

  explicit TargetPlaneCoordinates(const Vector3& origin = Vector3::Zero(),
                                  const Vector3& normal = Vector3::UnitZ(),
                                  const Vector3& in_plane_x = Vector3::UnitX())
      : origin_(origin) {
    for (int c = 0; c < 3; ++c) require_finite("origin", origin[c]);
    const T length = normal.norm();
    if (!(std::isfinite(length) && length > T(0)))
      throw invalid_argument("normal", "normal has length " + detail::format_value(length) +
                                           "; allowed range (0, inf), finite");
    const Vector3 n = normal / length;
    const Vector3 u = in_plane_x - in_plane_x.dot(n) * n;
    if (!(u.norm() > T(1e-6) * in_plane_x.norm()))
      throw invalid_argument("in_plane_x",
                             "in_plane_x must be finite and not parallel to the normal");
    x_axis_ = u.normalized();
    y_axis_ = n.cross(x_axis_);
  }

  [[nodiscard]] Vector2 operator()(const Vector3& point) const {
    const Vector3 r = point - origin_;
    return Vector2(r.dot(x_axis_), r.dot(y_axis_));
  }

private:
  Vector3 origin_, x_axis_, y_axis_;
};

// SpotCounter's squares round before their sum in every translation unit and lane: GCC would
// otherwise fuse a multiply and an add (-ffp-contract=fast) differently in the batches and the
// tail, and an impact exactly at the radius could count in one and not the other. (The plane
// coordinates above keep the compiler's rule.)
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC push_options
#pragma GCC optimize("fp-contract=off")
#endif

template <class T = double>
class SpotCounter {
public:
  using Vector2 = Eigen::Matrix<T, 2, 1>;

  /// r > 0 (m); the default is the paper's one shot diameter.
  explicit SpotCounter(T influence_radius = T(0.58e-3)) : radius_(influence_radius) {
    require_positive("influence_radius", influence_radius);
  }

  /// Number of recorded impacts within the influence radius of `point`.
  [[nodiscard]] std::size_t count(const Vector2& point) const {
    const Cell c = cell_of(point);
    const T r2 = radius_ * radius_;
    std::size_t n = 0;
    // The 3 x 3 cells around c (wrapped indices), tile by tile: at most 2 x 2 tiles.
    const std::int32_t x[3] = {wrap(c.x - 1), wrap(c.x), wrap(c.x + 1)};
    const std::int32_t y[3] = {wrap(c.y - 1), wrap(c.y), wrap(c.y + 1)};
    for (int i = 0; i < 3;) {
      const std::int32_t tx = tile_of(x[i]);
      int i_end = i + 1;
      while (i_end < 3 && tile_of(x[i_end]) == tx) ++i_end;
      for (int j = 0; j < 3;) {
        const std::int32_t ty = tile_of(y[j]);
        int j_end = j + 1;
        while (j_end < 3 && tile_of(y[j_end]) == ty) ++j_end;
        const auto tile = tiles_.find(key(tx, ty));
        if (tile != tiles_.end())
          for (int a = i; a < i_end; ++a)
            for (int b = j; b < j_end; ++b)
              n += tile->second[local(x[a], y[b])].count_within(point, r2);
        j = j_end;
      }
      i = i_end;
    }
    return n;
  }
  void record(const Vector2& point) {
    const Cell c = cell_of(point);
    const std::int32_t x = wrap(c.x), y = wrap(c.y);
    Bucket& b = tiles_[key(tile_of(x), tile_of(y))][local(x, y)];
    b.u.push_back(point[0]);
    b.v.push_back(point[1]);
    ++size_;
  }
  /// The count before this impact (0 for a first hit), then records it.
  std::size_t count_and_record(const Vector2& point) {
    const std::size_t n = count(point);
    record(point);
    return n;
  }

  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  [[nodiscard]] T influence_radius() const noexcept { return radius_; }
  void clear() {
    tiles_.clear();
    size_ = 0;
  }

private:
  struct Cell {
    std::int64_t x, y;
  };
  /// The impacts of one cell, their coordinates in two arrays.
  struct Bucket {
    std::vector<T> u, v;
    /// How many lie within r2's square root of p: |q - p|^2 <= r2 with the squares rounded
    /// before their sum (no fused multiply-add: the region's pragma), in xsimd batches.
    std::size_t count_within(const Vector2& p, T r2) const noexcept {
      using B = xsimd::batch<T>;
      const std::size_t n = u.size();
      const T pu = p[0], pv = p[1];
      std::size_t count = 0, k = 0;
      for (; k + B::size <= n; k += B::size) {
        const B du = B::load_unaligned(u.data() + k) - B(pu);
        const B dv = B::load_unaligned(v.data() + k) - B(pv);
        count += std::size_t(std::popcount(detail::lane_bits(du * du + dv * dv <= B(r2))));
      }
      for (; k < n; ++k) {
        const T du = u[k] - pu, dv = v[k] - pv;
        const T du2 = du * du, dv2 = dv * dv;  // two statements: Clang fuses within one only
        count += du2 + dv2 <= r2;
      }
      return count;
    }
    template <class Archive>
    void checkpoint(Archive& a) {
      a(u);
      a(v);
    }
  };
  struct KeyHash {
    std::size_t operator()(std::uint64_t k) const noexcept {  // splitmix64 finaliser
      k ^= k >> 30;
      k *= 0xbf58476d1ce4e5b9ULL;
      k ^= k >> 27;
      k *= 0x94d049bb133111ebULL;
      k ^= k >> 31;
      return static_cast<std::size_t>(k);
    }
  };

  Cell cell_of(const Vector2& p) const {
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]))
      throw simulation_error("SpotCounter: impact point (" + detail::format_value(p[0]) + ", " +
                             detail::format_value(p[1]) + ") is not finite");
    // Clamped before the cast (which would overflow); the 32-bit wrap happens in key().
    constexpr double limit = 0x1.0p62;
    const auto index = [&](T v) {
      const double i = std::floor(double(v) / double(radius_));
      return static_cast<std::int64_t>(std::fmax(-limit, std::fmin(limit, i)));
    };
    return {index(p[0]), index(p[1])};
  }
  static std::int32_t wrap(std::int64_t i) noexcept {
    return static_cast<std::int32_t>(static_cast<std::uint32_t>(i));
  }
  static constexpr int tile_bits = 4;  // 16 x 16 cells a tile
  using Tile = std::array<Bucket, std::size_t(1) << (2 * tile_bits)>;
  static std::int32_t tile_of(std::int32_t i) noexcept { return i >> tile_bits; }  // floor
  static std::size_t local(std::int32_t x, std::int32_t y) noexcept {
    constexpr std::int32_t mask = (1 << tile_bits) - 1;
    return (std::size_t(x & mask) << tile_bits) | std::size_t(y & mask);
  }
  /// The key of a tile, or of a cell in a checkpoint: the two 32-bit indices side by side.
  static std::uint64_t key(std::int32_t x, std::int32_t y) noexcept {
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(x)) << 32) |
           static_cast<std::uint32_t>(y);
  }

public:
  /// Checkpoint state (io/checkpoint.hpp): the non-empty cells as (cell key, bucket) pairs,
  /// the layout of a map from cell to bucket, then the size.
  template <class Archive>
  void checkpoint(Archive& a) {
    if constexpr (Archive::reading) {
      std::unordered_map<std::uint64_t, Bucket> cells;
      a(cells);
      tiles_.clear();
      for (auto& [cell, bucket] : cells) {
        const std::int32_t x = wrap(std::int64_t(cell >> 32)), y = wrap(std::int64_t(cell));
        tiles_[key(tile_of(x), tile_of(y))][local(x, y)] = std::move(bucket);
      }
    } else {
      std::uint64_t cells = 0;
      for (const auto& tile : tiles_)
        for (const Bucket& b : tile.second) cells += !b.u.empty();
      a(cells);
      for (auto& [tile_key, tile] : tiles_) {
        const std::int32_t tx = wrap(std::int64_t(tile_key >> 32));
        const std::int32_t ty = wrap(std::int64_t(tile_key));
        for (std::size_t k = 0; k < tile.size(); ++k) {
          if (tile[k].u.empty()) continue;
          const std::int32_t lx = std::int32_t(k >> tile_bits);
          const std::int32_t ly = std::int32_t(k & ((std::size_t(1) << tile_bits) - 1));
          // The tile's first cell plus the local offset, in 32-bit wrapped arithmetic.
          std::uint64_t cell = key(wrap(std::int64_t(std::uint32_t(tx) << tile_bits) + lx),
                                   wrap(std::int64_t(std::uint32_t(ty) << tile_bits) + ly));
          a(cell);
          a(tile[k]);
        }
      }
    }
    a(size_);
  }

private:
  T radius_;
  std::unordered_map<std::uint64_t, Tile, KeyHash> tiles_;
  std::size_t size_ = 0;
};

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC pop_options
#endif

}  // namespace peendem
