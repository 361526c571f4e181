// tests/support/box_mesh.hpp: an axis-aligned box as a triangle mesh, the mesh the scene tests
// set beside the analytic Box.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include "peendem/geometry/mesh.hpp"

namespace peendem_test {

/// The box [lo, hi] as 12 outward-facing triangles.
inline peendem::TriangleMesh<double> box_mesh(const Eigen::Vector3d& lo,
                                              const Eigen::Vector3d& hi) {
  std::vector<Eigen::Vector3d> v;
  for (int k = 0; k < 8; ++k)
    v.emplace_back(k & 1 ? hi.x() : lo.x(), k & 2 ? hi.y() : lo.y(), k & 4 ? hi.z() : lo.z());
  // Faces by corner indices (bit 0 = x, 1 = y, 2 = z), counter-clockwise seen from outside.
  const std::array<std::array<std::uint32_t, 4>, 6> faces = {{{0, 2, 3, 1},  // -z
                                                              {4, 5, 7, 6},  // +z
                                                              {0, 1, 5, 4},  // -y
                                                              {2, 6, 7, 3},  // +y
                                                              {0, 4, 6, 2},  // -x
                                                              {1, 3, 7, 5}}};
  std::vector<std::array<std::uint32_t, 3>> t;
  for (const auto& f : faces) {
    t.push_back({f[0], f[1], f[2]});
    t.push_back({f[0], f[2], f[3]});
  }
  return peendem::TriangleMesh<double>(std::move(v), std::move(t));
}

}  // namespace peendem_test
