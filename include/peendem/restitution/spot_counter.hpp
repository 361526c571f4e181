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
// Cell indices are wrapped to 32 bits per axis: far-apart cells may share a bucket, which
// costs time but never correctness, since every candidate's distance is checked.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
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
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy) {
        const auto bucket = cells_.find(key(c.x + dx, c.y + dy));
        if (bucket != cells_.end()) n += bucket->second.count_within(point, r2);
      }
    return n;
  }
  void record(const Vector2& point) {
    const Cell c = cell_of(point);
    Bucket& b = cells_[key(c.x, c.y)];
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
    cells_.clear();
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
  static std::uint64_t key(std::int64_t x, std::int64_t y) noexcept {
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(x)) << 32) |
           static_cast<std::uint32_t>(y);
  }

public:
  /// Checkpoint state (io/checkpoint.hpp).
  template <class Archive>
  void checkpoint(Archive& a) {
    a(cells_);
    a(size_);
  }

private:
  T radius_;
  std::unordered_map<std::uint64_t, Bucket, KeyHash> cells_;
  std::size_t size_ = 0;
};

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC pop_options
#endif

}  // namespace peendem
