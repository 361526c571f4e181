// TriangleMesh contacts: a 12-triangle cube and a finely tessellated box against Box, a
// 2-triangle square against Rectangle, one contact per touched feature, concave corners,
// the grid against testing every triangle alone, and input validation.
#include <doctest/doctest.h>

#include "support/invalid_argument.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "peendem/geometry/mesh.hpp"
#include "peendem/geometry/walls.hpp"

using peendem::Box;
using peendem::MeshFeature;
using peendem::Rectangle;
using peendem::TriangleMesh;
using peendem::WallContact;

namespace {
template <class T>
using V3 = Eigen::Matrix<T, 3, 1>;
using Tri = std::array<std::uint32_t, 3>;

template <class T>
T tolerance() {
  return sizeof(T) == 4 ? T(2e-5) : T(1e-11);
}

// Quads given counter-clockwise seen from outside, split along a diagonal.
void add_quad(std::vector<Tri>& triangles, std::uint32_t a, std::uint32_t b, std::uint32_t c,
              std::uint32_t d) {
  triangles.push_back({a, b, c});
  triangles.push_back({a, c, d});
}

// Vertex i of the cube is at (bit 0, bit 1, bit 2) of i, scaled into [lo, hi].
template <class T>
TriangleMesh<T> cube_mesh(const V3<T>& lo, const V3<T>& hi) {
  std::vector<V3<T>> v;
  for (int i = 0; i < 8; ++i) v.emplace_back(i & 1 ? hi[0] : lo[0], i & 2 ? hi[1] : lo[1], i & 4 ? hi[2] : lo[2]);
  std::vector<Tri> t;
  add_quad(t, 0, 4, 6, 2);  // -x
  add_quad(t, 1, 3, 7, 5);  // +x
  add_quad(t, 0, 1, 5, 4);  // -y
  add_quad(t, 2, 6, 7, 3);  // +y
  add_quad(t, 0, 2, 3, 1);  // -z
  add_quad(t, 4, 5, 7, 6);  // +z
  return TriangleMesh<T>(v, t);
}

// Each face an n x n grid of quads, each face with its own copy of the border vertices (the
// constructor must merge them: coordinates are computed by the same expression on every face).
template <class T>
TriangleMesh<T> tessellated_box(const V3<T>& lo, const V3<T>& hi, int n) {
  const auto coordinate = [&](int axis, int i) { return lo[axis] + (hi[axis] - lo[axis]) * T(i) / T(n); };
  std::vector<V3<T>> v;
  std::vector<Tri> t;
  for (int axis = 0; axis < 3; ++axis)
    for (const int side : {0, 1}) {
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;  // e_a x e_b = +e_axis
      const auto first = std::uint32_t(v.size());
      for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= n; ++j) {
          V3<T> p;
          p[axis] = side ? hi[axis] : lo[axis];
          p[a] = coordinate(a, i);
          p[b] = coordinate(b, j);
          v.push_back(p);
        }
      const auto at = [&](int i, int j) { return first + std::uint32_t(i * (n + 1) + j); };
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          if (side) add_quad(t, at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
          else add_quad(t, at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j));
        }
    }
  return TriangleMesh<T>(v, t);
}

// Box feature id 9 kx + 3 ky + kz: the number of axes outside the extent is 1 for a face,
// 2 for an edge, 3 for a corner.
MeshFeature kind_of_box_feature(std::uint32_t id) {
  int outside = 0;
  for (const std::uint32_t k : {id / 9, id / 3 % 3, id % 3}) outside += k != 1;
  return outside == 1 ? MeshFeature::face : outside == 2 ? MeshFeature::edge : MeshFeature::vertex;
}

template <class T>
void check_same_contact(const WallContact<T>& mesh, const WallContact<T>& wall, T scale) {
  const T tol = tolerance<T>() * scale;
  CHECK(std::abs(mesh.overlap - wall.overlap) <= tol);
  CHECK((mesh.normal - wall.normal).norm() <= tolerance<T>() * T(10));
  CHECK((mesh.point - wall.point).norm() <= tol);
}

using peendem_test::parameter_and_message_of;

// Compares a mesh with a Box for random spheres whose centres lie outside the box.
template <class T>
std::array<int, 3> compare_with_box(const TriangleMesh<T>& mesh, const Box<T>& box, int trials,
                                    unsigned seed) {
  std::mt19937 rng(seed);
  const V3<T> lo = box.min_corner(), hi = box.max_corner(), size = hi - lo;
  std::uniform_real_distribution<T> u(T(-0.4), T(1.4)), radius(T(0.05), T(0.45));
  std::array<int, 3> by_kind{};
  for (int trial = 0; trial < trials; ++trial) {
    const V3<T> c = lo + V3<T>(u(rng), u(rng), u(rng)).cwiseProduct(size);
    if ((c.array() >= lo.array()).all() && (c.array() <= hi.array()).all()) continue;
    const T r = radius(rng) * size.maxCoeff();
    const auto wall = box.contact(c, r);
    const auto found = mesh.contacts(c, r);
    REQUIRE(found.size() == (wall.touching() ? 1u : 0u));
    if (found.empty()) continue;
    check_same_contact(found[0], wall, size.maxCoeff());
    const MeshFeature kind = kind_of_box_feature(wall.feature);
    CHECK(peendem::mesh_feature_kind(found[0].feature) == kind);
    ++by_kind[static_cast<int>(kind)];
  }
  return by_kind;
}
}  // namespace

TEST_CASE("feature ids encode kind and index") {
  for (const MeshFeature kind : {MeshFeature::vertex, MeshFeature::edge, MeshFeature::face})
    for (const std::uint32_t index : {0u, 1u, 12345u, (1u << 30) - 1}) {
      const std::uint32_t id = peendem::mesh_feature_id(kind, index);
      CHECK(peendem::mesh_feature_kind(id) == kind);
      CHECK(peendem::mesh_feature_index(id) == index);
    }
}

TEST_CASE_TEMPLATE("a 12-triangle cube gives the contacts of Box, one per touched feature", T, double, float) {
  const V3<T> lo(T(-0.015), T(-0.015), T(-0.03)), hi(T(0.015), T(0.015), 0);
  const auto mesh = cube_mesh(lo, hi);
  CHECK(mesh.vertices().size() == 8);
  CHECK(mesh.edges().size() == 18);
  for (std::size_t t = 0; t < 12; ++t)  // outward: the normal points away from the centre
    CHECK(mesh.normal(t).dot(mesh.vertices()[mesh.triangles()[t][0]] - (lo + hi) / 2) > 0);
  const Box<T> box(lo, hi);
  const auto by_kind = compare_with_box(mesh, box, 4000, 11);
  // All three regions are exercised: faces, edges, corners.
  CHECK(by_kind[static_cast<int>(MeshFeature::face)] > 100);
  CHECK(by_kind[static_cast<int>(MeshFeature::edge)] > 100);
  CHECK(by_kind[static_cast<int>(MeshFeature::vertex)] > 20);
}

TEST_CASE("cube mesh: shared edges, shared vertices and the split diagonal give one contact") {
  using V = V3<double>;
  const auto mesh = cube_mesh<double>(V(0, 0, 0), V(1, 1, 1));
  const Box<double> box(V(0, 0, 0), V(1, 1, 1));
  const double r = 0.5;
  // Over the top +x edge, on the bisector: the edge is shared by 2 triangles (top, +x side).
  // Over the top corner (1,1,1) on the diagonal: shared by 5 triangles.
  // Above the middle of the top face: exactly on the diagonal splitting it, in 2 triangles.
  // Above a point of the top face on its diagonal near the corner; beside the +x face; level
  // with the top face straight out of the +x face (a face contact at its border, as Box says);
  // over the top +y edge.
  const V centres[] = {V(1.2, 0.5, 1.2), V(1.2, 1.2, 1.2), V(0.5, 0.5, 1.3), V(0.9, 0.9, 1.1),
                       V(1.3, 0.25, 0.5), V(1.2, 0.5, 1.0), V(0.5, 1.1, 1.1)};
  const MeshFeature kinds[] = {MeshFeature::edge, MeshFeature::vertex, MeshFeature::face,
                               MeshFeature::face, MeshFeature::face, MeshFeature::face, MeshFeature::edge};
  for (int i = 0; i < 7; ++i) {
    CAPTURE(i);
    const auto found = mesh.contacts(centres[i], r);
    REQUIRE(found.size() == 1);
    CHECK(peendem::mesh_feature_kind(found[0].feature) == kinds[i]);
    check_same_contact(found[0], box.contact(centres[i], r), 1.0);
  }
  // The edge contact names the edge between vertices 5 (1,0,1) and 7 (1,1,1).
  const auto edge = mesh.edges()[peendem::mesh_feature_index(mesh.contacts(centres[0], r)[0].feature)];
  CHECK(edge == std::array<std::uint32_t, 2>{5, 7});
  CHECK(peendem::mesh_feature_index(mesh.contacts(centres[1], r)[0].feature) == 7);
  // append_contacts appends after what is already there.
  std::vector<WallContact<double>> buffer(2);
  mesh.append_contacts(centres[0], r, buffer);
  mesh.append_contacts(centres[1], r, buffer);
  CHECK(buffer.size() == 4);
}

TEST_CASE("a finely tessellated box (welded from per-face grids) gives the contacts of Box") {
  using V = V3<double>;
  const int n = 24;
  const V lo(-0.015, -0.015, -0.03), hi(0.015, 0.015, 0);
  const auto mesh = tessellated_box<double>(lo, hi, n);
  // Closed surface of 12 n^2 triangles: Euler gives V = 6 n^2 + 2, E = 18 n^2 if welded.
  CHECK(mesh.triangles().size() == std::size_t(12 * n * n));
  CHECK(mesh.vertices().size() == std::size_t(6 * n * n + 2));
  CHECK(mesh.edges().size() == std::size_t(18 * n * n));
  for (std::size_t e = 0; e < mesh.edges().size(); ++e) CHECK(mesh.edge_triangles(e).size() == 2);
  const auto by_kind = compare_with_box(mesh, Box<double>(lo, hi), 3000, 5);
  CHECK(by_kind[0] > 20);
  CHECK(by_kind[1] > 100);
  CHECK(by_kind[2] > 100);
  // Shot-sized spheres pressed into the top face anywhere: one contact each.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.015, 0.015);
  const double r = 0.29e-3;
  for (int trial = 0; trial < 2000; ++trial) {
    const V c(u(rng), u(rng), 0.2e-3);
    const auto found = mesh.contacts(c, r);
    REQUIRE(found.size() == 1);
    CHECK(found[0].overlap == doctest::Approx(0.09e-3).epsilon(1e-9).scale(0));
  }
}

TEST_CASE_TEMPLATE("a square of 2 triangles gives the contacts of Rectangle (front side)", T, double, float) {
  // Square [-1, 1] x [-0.5, 1.5] in the plane z = 0.25, facing +z.
  const T z = T(0.25);
  std::vector<V3<T>> v = {V3<T>(-1, T(-0.5), z), V3<T>(1, T(-0.5), z), V3<T>(1, T(1.5), z), V3<T>(-1, T(1.5), z)};
  const TriangleMesh<T> square(v, {Tri{0, 1, 2}, Tri{0, 2, 3}});
  const Rectangle<T> rect(V3<T>(0, T(0.5), z), V3<T>(0, 0, 1), V3<T>(1, 0, 0), 1, 1);
  std::mt19937 rng(17);
  std::uniform_real_distribution<T> x(T(-1.6), T(1.6)), y(T(-1.1), T(2.1)), height(T(0), T(0.6)),
      radius(T(0.05), T(0.7));
  std::array<int, 3> by_kind{};
  for (int trial = 0; trial < 4000; ++trial) {
    const V3<T> c(x(rng), y(rng), z + height(rng));
    const T r = radius(rng);
    const auto wall = rect.contact(c, r);
    const auto found = square.contacts(c, r);
    REQUIRE(found.size() == (wall.touching() ? 1u : 0u));
    if (found.empty()) continue;
    check_same_contact(found[0], wall, T(1));
    // Rectangle feature 3 ku + kv: 4 face, odd an edge, else a corner.
    const MeshFeature kind = wall.feature == 4   ? MeshFeature::face
                             : wall.feature % 2 ? MeshFeature::edge
                                                : MeshFeature::vertex;
    CHECK(peendem::mesh_feature_kind(found[0].feature) == kind);
    ++by_kind[static_cast<int>(kind)];
  }
  CHECK(by_kind[0] > 50);
  CHECK(by_kind[1] > 200);
  CHECK(by_kind[2] > 200);
  // One-sided: behind the square there is no contact (a Rectangle would be solid there).
  CHECK(square.contacts(V3<T>(0, T(0.5), z - T(0.1)), T(0.5)).empty());
}

TEST_CASE("concave corner: a sphere pressing floor and wall gets one contact on each") {
  using V = V3<double>;
  // Floor z = 0 over [0,1]^2 facing +z, wall x = 0 over y, z in [0,1] facing +x.
  const std::vector<V> v = {V(0, 0, 0), V(1, 0, 0), V(1, 1, 0), V(0, 1, 0), V(0, 0, 1), V(0, 1, 1)};
  std::vector<Tri> t;
  add_quad(t, 0, 1, 2, 3);
  add_quad(t, 0, 3, 5, 4);
  const TriangleMesh<double> corner(v, t);
  CHECK(corner.normal(0) == V(0, 0, 1));
  CHECK(corner.normal(2) == V(1, 0, 0));
  for (const auto& [c, r] : {std::pair{V(0.2, 0.5, 0.3), 0.4}, std::pair{V(0.05, 0.3, 0.07), 0.1},
                             std::pair{V(0.3, 0.5, 0.3), 0.35}}) {
    auto found = corner.contacts(c, r);
    std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.normal[2] > b.normal[2]; });
    const double floor_overlap = r - c[2], wall_overlap = r - c[0];
    REQUIRE(found.size() == std::size_t(floor_overlap > 0) + std::size_t(wall_overlap > 0));
    std::size_t i = 0;
    if (floor_overlap > 0) {
      CHECK(found[i].overlap == doctest::Approx(floor_overlap));
      CHECK(found[i].point == V(c[0], c[1], 0));
      ++i;
    }
    if (wall_overlap > 0) {
      CHECK(found[i].overlap == doctest::Approx(wall_overlap));
      CHECK((found[i].point - V(0, c[1], c[2])).norm() < 1e-15);
    }
  }
}

TEST_CASE("one-sided surface: a thin plate pushes only from the side the sphere is on") {
  using V = V3<double>;
  const auto plate = cube_mesh<double>(V(0, 0, 0), V(1, 1, 0.01));
  const auto above = plate.contacts(V(0.5, 0.5, 0.05), 0.1);
  REQUIRE(above.size() == 1);
  CHECK(above[0].normal == V(0, 0, 1));
  CHECK(above[0].overlap == doctest::Approx(0.06));
  const auto below = plate.contacts(V(0.5, 0.5, -0.03), 0.1);
  REQUIRE(below.size() == 1);
  CHECK(below[0].normal == V(0, 0, -1));
  // A centre inside the solid finds no face it is in front of.
  CHECK(cube_mesh<double>(V(0, 0, 0), V(1, 1, 1)).contacts(V(0.5, 0.5, 0.9), 0.2).empty());
  // NaN centre: no contact, no crash.
  CHECK(plate.contacts(V(std::nan(""), 0, 0), 0.1).empty());
}

// The grid must find exactly what testing every triangle alone finds.
TEST_CASE("grid query equals testing every triangle on its own") {
  using V = V3<double>;
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> u(0, 1), small(-0.04, 0.04);
  std::vector<V> v;
  std::vector<Tri> t;
  std::vector<TriangleMesh<double>> singles;
  for (std::uint32_t i = 0; i < 600; ++i) {
    const V base(u(rng), u(rng), u(rng) * 0.2);
    const V a = base, b = base + V(small(rng), small(rng), small(rng)), c = base + V(small(rng), small(rng), small(rng));
    if ((b - a).cross(c - a).norm() < 1e-6) continue;
    const auto first = std::uint32_t(v.size());
    v.insert(v.end(), {a, b, c});
    t.push_back({first, first + 1, first + 2});
    singles.emplace_back(std::vector<V>{a, b, c}, std::vector<Tri>{{0, 1, 2}});
  }
  const TriangleMesh<double> soup(v, t);
  int touching = 0;
  for (int trial = 0; trial < 1500; ++trial) {
    const V c(u(rng) * 1.2 - 0.1, u(rng) * 1.2 - 0.1, u(rng) * 0.3 - 0.05);
    const double r = 0.01 + 0.05 * u(rng);
    std::vector<double> expected, got;
    for (const auto& single : singles)
      for (const auto& contact : single.contacts(c, r)) expected.push_back(contact.overlap);
    for (const auto& contact : soup.contacts(c, r)) got.push_back(contact.overlap);
    std::sort(expected.begin(), expected.end());
    std::sort(got.begin(), got.end());
    REQUIRE(got.size() == expected.size());
    for (std::size_t i = 0; i < got.size(); ++i) CHECK(got[i] == expected[i]);
    touching += !got.empty();
  }
  CHECK(touching > 300);
}

TEST_CASE("mesh input is validated") {
  using V = V3<double>;
  const std::vector<V> v = {V(0, 0, 0), V(1, 0, 0), V(0, 1, 0)};
  CHECK(parameter_and_message_of([&] { TriangleMesh<double>(v, {}); }).rfind("triangles|triangles is empty", 0) == 0);
  CHECK(parameter_and_message_of([&] { TriangleMesh<double>(v, {Tri{0, 1, 3}}); })
            .find("triangles[0] = (0, 1, 3) is outside the allowed range: vertex indices below 3") != std::string::npos);
  CHECK(parameter_and_message_of([&] { TriangleMesh<double>({V(0, 0, 0), V(1, 0, 0), V(2, 0, 0)}, {Tri{0, 1, 2}}); })
            .find("degenerate") != std::string::npos);
  // Identical coordinates merge: this triangle has two equal corners.
  CHECK(parameter_and_message_of([&] { TriangleMesh<double>({V(0, 0, 0), V(1, 0, 0), V(1, 0, 0)}, {Tri{0, 1, 2}}); })
            .rfind("triangles|", 0) == 0);
  CHECK(parameter_and_message_of([&] { TriangleMesh<double>({V(0, 0, 0), V(1, 0, 0), V(0, INFINITY, 0)}, {Tri{0, 1, 2}}); })
            .find("vertices[2] = (0, inf, 0) is outside the allowed range finite vectors") != std::string::npos);
}
