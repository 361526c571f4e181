// peendem/geometry/wall_contact.hpp: the contact of a sphere with a rigid wall, the result every
// wall type (Plane, Rectangle, Box, TriangleMesh) returns. SI units (m).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>

#include "peendem/core/error.hpp"

namespace peendem {

/// Contact of a sphere (centre c, radius r) with a wall.
/// `overlap` = r - (distance from c to the wall surface): > 0 in contact; for the single walls
/// (Plane, Rectangle, Box) it is also returned out of contact, as minus the gap.
/// `normal` is the unit vector from the wall toward the sphere centre (the direction the wall
/// pushes the sphere); `point` the nearest point on the wall surface; `feature` the id of the
/// face, edge or vertex touched (its meaning is defined by each wall type), so a caller can keep
/// tangential history per contact and per feature.
template <class T = double>
struct WallContact {
  using Vector3 = Eigen::Matrix<T, 3, 1>;

  T overlap{};
  Vector3 normal = Vector3::Zero();
  Vector3 point = Vector3::Zero();
  std::uint32_t feature{};

  [[nodiscard]] bool touching() const noexcept { return overlap > T(0); }
};

namespace detail {

/// Tolerance for "the same point" and "the same direction" tests: sqrt(machine epsilon),
/// relative to the length that sets the scale (radius, distance).
template <class T>
constexpr T geometric_tolerance() noexcept {
  if constexpr (sizeof(T) <= 4) return T(3.5e-4);  // ~ sqrt(FLT_EPSILON)
  else return T(1.5e-8);                           // ~ sqrt(DBL_EPSILON)
}

template <class T>
std::string format_vector(const Eigen::Matrix<T, 3, 1>& v) {
  std::ostringstream out;
  out.precision(9);
  out << '(' << v[0] << ", " << v[1] << ", " << v[2] << ')';
  return out.str();
}

template <class T>
void require_finite_vector(std::string_view parameter, const Eigen::Matrix<T, 3, 1>& v) {
  if (v.allFinite()) return;
  throw_out_of_range(parameter, format_vector(v), "finite vectors");
}

/// The vector scaled to unit length; throws unless it is finite and non-zero.
template <class T>
Eigen::Matrix<T, 3, 1> require_direction(std::string_view parameter,
                                         const Eigen::Matrix<T, 3, 1>& v) {
  const T length = v.norm();
  if (v.allFinite() && std::isfinite(length) && length > T(0)) return v / length;
  throw_out_of_range(parameter, format_vector(v), "non-zero finite vectors");
}

// The two distance formulas every wall uses; each wall only finds its closest point.

/// Contact with a flat face of unit normal n, the centre at signed distance s in front of it
/// (s < 0: behind, inside the solid). overlap = r - s, normal n, point = c - s n.
template <class T>
WallContact<T> contact_with_face(const Eigen::Matrix<T, 3, 1>& centre, T radius,
                                 const Eigen::Matrix<T, 3, 1>& unit_normal, T signed_distance,
                                 std::uint32_t feature) {
  return {radius - signed_distance, unit_normal, centre - signed_distance * unit_normal, feature};
}

/// Contact whose nearest wall point is `closest` (an edge or a corner), seen from outside:
/// overlap = r - |c - q|, normal (c - q)/|c - q|. A centre exactly on the wall has no direction:
/// `fallback_normal` is used.
template <class T>
WallContact<T> contact_with_point(const Eigen::Matrix<T, 3, 1>& centre, T radius,
                                  const Eigen::Matrix<T, 3, 1>& closest,
                                  const Eigen::Matrix<T, 3, 1>& fallback_normal,
                                  std::uint32_t feature) {
  const Eigen::Matrix<T, 3, 1> offset = centre - closest;
  const T distance = offset.norm();
  const Eigen::Matrix<T, 3, 1> normal =
      distance > T(0) ? Eigen::Matrix<T, 3, 1>(offset / distance) : fallback_normal;
  return {radius - distance, normal, closest, feature};
}

}  // namespace detail
}  // namespace peendem
