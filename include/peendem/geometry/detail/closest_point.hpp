// peendem/geometry/detail/closest_point.hpp: closest point of a triangle to a point, and which
// part of the triangle (vertex, edge or interior) it lies on. SI units (m).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <limits>
#include <cstdint>

namespace peendem::detail {

/// Where on triangle (a, b, c) the closest point lies. Edges are named by their end vertices.
enum class TriangleRegion : std::uint8_t { vertex_a, vertex_b, vertex_c, edge_ab, edge_bc, edge_ca, face };

template <class T>
struct TriangleClosestPoint {
  Eigen::Matrix<T, 3, 1> point;
  TriangleRegion region;
};

/// Closest point on triangle (a, b, c) to p, by testing p against the Voronoi regions of the
/// vertices, then of the edges, then the face: C. Ericson, Real-Time Collision Detection (2005),
/// section 5.1.5, ClosestPtPointTriangle. Needs a non-degenerate triangle only in the face branch.
template <class T>
TriangleClosestPoint<T> closest_point_on_triangle(const Eigen::Matrix<T, 3, 1>& p,
                                                  const Eigen::Matrix<T, 3, 1>& a,
                                                  const Eigen::Matrix<T, 3, 1>& b,
                                                  const Eigen::Matrix<T, 3, 1>& c) {
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  const Vector3 ab = b - a, ac = c - a, ap = p - a;
  const T d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= T(0) && d2 <= T(0)) return {a, TriangleRegion::vertex_a};

  const Vector3 bp = p - b;
  const T d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= T(0) && d4 <= d3) return {b, TriangleRegion::vertex_b};

  const T vc = d1 * d4 - d3 * d2;
  if (vc <= T(0) && d1 >= T(0) && d3 <= T(0))
    return {Vector3(a + (d1 / (d1 - d3)) * ab), TriangleRegion::edge_ab};

  const Vector3 cp = p - c;
  const T d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= T(0) && d5 <= d6) return {c, TriangleRegion::vertex_c};

  const T vb = d5 * d2 - d1 * d6;
  if (vb <= T(0) && d2 >= T(0) && d6 <= T(0))
    return {Vector3(a + (d2 / (d2 - d6)) * ac), TriangleRegion::edge_ca};

  const T va = d3 * d6 - d5 * d4;
  if (va <= T(0) && (d4 - d3) >= T(0) && (d5 - d6) >= T(0))
    return {Vector3(b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b)), TriangleRegion::edge_bc};

  const T denominator = T(1) / (va + vb + vc);
  return {Vector3(a + ab * (vb * denominator) + ac * (vc * denominator)), TriangleRegion::face};
}

/// True if the triangle's area is zero to rounding: |(b - a) x (c - a)| <= 16 eps (longest edge)^2.
template <class T>
bool triangle_is_degenerate(const Eigen::Matrix<T, 3, 1>& a, const Eigen::Matrix<T, 3, 1>& b,
                            const Eigen::Matrix<T, 3, 1>& c) {
  const T longest2 = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
  const T twice_area = (b - a).cross(c - a).norm();
  return !(twice_area > T(16) * std::numeric_limits<T>::epsilon() * longest2);
}

}  // namespace peendem::detail
