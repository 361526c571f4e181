// peendem/geometry/mesh.hpp: a rigid wall made of triangles, and the contacts of a sphere with
// it. SI units (m).
//
// Surface model: one-sided. A triangle (a, b, c) faces the side its normal (b - a) x (c - a)
// points to (counter-clockwise seen from outside, the STL convention); the solid is behind.
// A sphere touches the mesh wherever the distance from its centre to the surface has a local
// minimum below the radius, seen from the front:
//  - face:   the centre projects inside a triangle and is in front of it (0 <= s < r);
//  - edge:   the nearest point of a triangle is inside one of its edges, no triangle sharing
//            the edge has a nearer point next to it (the centre is in the edge's Voronoi region
//            of the surface), and the centre is in front of at least one of those triangles;
//  - vertex: likewise, no edge leaving the vertex leads closer to the centre.
// So a sphere over an edge shared by two triangles, over a vertex shared by many, or on a flat
// region tessellated into many triangles gives ONE contact; a sphere in a concave corner gives
// one per wall it presses. Contacts found by several triangles are merged by feature id, and
// contacts at the same point (within sqrt(eps) r) are merged keeping face over edge over vertex.
//
// Not modelled: a centre behind the surface (the sphere more than half-way in) gives no
// contact, so thin parts (thinner than r) do not push from their back face; the time step must
// keep overlaps well below r (the paper's 100 m/s impacts reach 0.1 r). Triangles must be
// consistently oriented. Vertices with identical coordinates are merged, so neighbours are
// found by shared indices. A uniform grid over the triangles' bounding boxes, built once in the
// constructor, finds the candidate triangles of a query.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include "peendem/core/error.hpp"
#include "peendem/geometry/detail/closest_point.hpp"
#include "peendem/geometry/wall_contact.hpp"

namespace peendem {

/// What a mesh contact touches.
enum class MeshFeature : std::uint32_t { vertex = 0, edge = 1, face = 2 };

/// Feature ids of TriangleMesh contacts: the kind in the top two bits, below it the index of
/// the vertex, edge (TriangleMesh::edges()) or triangle.
constexpr std::uint32_t mesh_feature_id(MeshFeature kind, std::uint32_t index) noexcept {
  return (static_cast<std::uint32_t>(kind) << 30) | index;
}
constexpr MeshFeature mesh_feature_kind(std::uint32_t id) noexcept {
  return static_cast<MeshFeature>(id >> 30);
}
constexpr std::uint32_t mesh_feature_index(std::uint32_t id) noexcept {
  return id & ((std::uint32_t(1) << 30) - 1);
}

template <class T = double>
class TriangleMesh {
public:
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  using Triangle = std::array<std::uint32_t, 3>;
  using Edge = std::array<std::uint32_t, 2>;

  /// Validates: at least one triangle, finite vertices, indices in range, no zero-area
  /// triangle (after merging identical vertices), fewer than 2^30 vertices, edges, triangles.
  TriangleMesh(std::vector<Vector3> vertices, std::vector<Triangle> triangles)
      : vertices_(std::move(vertices)), triangles_(std::move(triangles)) {
    validate_input();
    merge_identical_vertices();
    for (std::size_t t = 0; t < triangles_.size(); ++t) {
      const Triangle& tri = triangles_[t];
      const Vector3 &a = vertices_[tri[0]], &b = vertices_[tri[1]], &c = vertices_[tri[2]];
      if (detail::triangle_is_degenerate(a, b, c))
        throw invalid_argument("triangles", "triangles[" + std::to_string(t) + "] with corners " +
                                                detail::format_vector(a) + ", " +
                                                detail::format_vector(b) + ", " +
                                                detail::format_vector(c) +
                                                " is degenerate (zero area): allowed are "
                                                "triangles of non-zero area");
      normals_.push_back((b - a).cross(c - a).normalized());
    }
    build_topology();
    build_grid();
  }

  [[nodiscard]] const std::vector<Vector3>& vertices() const noexcept { return vertices_; }
  [[nodiscard]] const std::vector<Triangle>& triangles() const noexcept { return triangles_; }
  /// Unique undirected edges, each (lower index, higher index).
  [[nodiscard]] const std::vector<Edge>& edges() const noexcept { return edges_; }
  /// Unit outward normal of triangle t.
  [[nodiscard]] const Vector3& normal(std::size_t t) const { return normals_[t]; }
  /// Edge indices of triangle t: (a,b), (b,c), (c,a).
  [[nodiscard]] const Triangle& triangle_edges(std::size_t t) const { return triangle_edges_[t]; }
  /// Triangles sharing edge e (two on a closed manifold mesh, one on a border).
  [[nodiscard]] std::span<const std::uint32_t> edge_triangles(std::size_t e) const {
    return {edge_triangles_.data() + edge_triangle_start_[e],
            edge_triangles_.data() + edge_triangle_start_[e + 1]};
  }
  /// Bounding box of the triangles.
  [[nodiscard]] const Vector3& min_corner() const noexcept { return lower_; }
  [[nodiscard]] const Vector3& max_corner() const noexcept { return upper_; }

  /// Appends to `out` the distinct contacts of the sphere (centre, radius > 0) with the mesh,
  /// overlap > 0 each (see the surface model above). Reuse `out` to avoid allocation. Thread
  /// safe: the mesh is not modified. A non-finite centre gives no contact.
  void append_contacts(const Vector3& centre, T radius, std::vector<WallContact<T>>& out) const {
    const std::size_t first = out.size();
    const Vector3 lo = centre.array() - radius, hi = centre.array() + radius;
    // Written so that NaN fails the test.
    if (!((hi.array() >= lower_.array()).all() && (lo.array() <= upper_.array()).all())) return;
    const std::array<int, 3> cell_lo = cell_of(lo), cell_hi = cell_of(hi);
    for (int z = cell_lo[2]; z <= cell_hi[2]; ++z)
      for (int y = cell_lo[1]; y <= cell_hi[1]; ++y)
        for (int x = cell_lo[0]; x <= cell_hi[0]; ++x) {
          const std::size_t cell = (std::size_t(z) * dims_[1] + y) * dims_[0] + x;
          for (std::size_t i = cell_start_[cell]; i < cell_start_[cell + 1]; ++i) {
            const std::uint32_t t = cell_triangles_[i];
            // A triangle in several cells is tested once: in the first cell its range and the
            // query's share.
            const std::array<int, 3>& t_lo = triangle_first_cell_[t];
            if (x != std::max(t_lo[0], cell_lo[0]) || y != std::max(t_lo[1], cell_lo[1]) ||
                z != std::max(t_lo[2], cell_lo[2]))
              continue;
            // Cheap rejection: the sphere misses the triangle's bounding box.
            const Vector3 gap = (triangle_lower_[t] - centre).cwiseMax(centre - triangle_upper_[t]).cwiseMax(T(0));
            if (!(gap.squaredNorm() < radius * radius)) continue;
            add_triangle_contact(t, centre, radius, out, first);
          }
        }
  }

  [[nodiscard]] std::vector<WallContact<T>> contacts(const Vector3& centre, T radius) const {
    std::vector<WallContact<T>> out;
    append_contacts(centre, radius, out);
    return out;
  }

private:
  static constexpr std::size_t max_count = std::size_t(1) << 30;

  void validate_input() const {
    if (triangles_.empty())
      throw invalid_argument("triangles", "triangles is empty: a mesh needs at least one triangle");
    if (vertices_.size() >= max_count || triangles_.size() >= max_count / 2)
      throw invalid_argument("triangles", "the mesh has " + std::to_string(triangles_.size()) +
                                              " triangles and " + std::to_string(vertices_.size()) +
                                              " vertices: allowed are fewer than 2^29 and 2^30");
    for (std::size_t i = 0; i < vertices_.size(); ++i)
      if (!vertices_[i].allFinite())
        throw invalid_argument("vertices", "vertices[" + std::to_string(i) + "] = " +
                                               detail::format_vector(vertices_[i]) +
                                               " is outside the allowed range finite vectors");
    for (std::size_t t = 0; t < triangles_.size(); ++t)
      for (const std::uint32_t v : triangles_[t])
        if (v >= vertices_.size())
          throw invalid_argument(
              "triangles", "triangles[" + std::to_string(t) + "] = (" +
                               std::to_string(triangles_[t][0]) + ", " +
                               std::to_string(triangles_[t][1]) + ", " +
                               std::to_string(triangles_[t][2]) +
                               ") is outside the allowed range: vertex indices below " +
                               std::to_string(vertices_.size()));
  }

  struct CoordinatesHash {
    std::size_t operator()(const std::array<T, 3>& x) const noexcept {
      std::size_t h = 0;  // std::hash<T> maps -0 and +0 alike, as == compares them equal
      for (const T c : x) h = h * 1000003u ^ std::hash<T>{}(c);
      return h;
    }
  };

  // Exact match: vertices written once per triangle (STL) become shared indices.
  void merge_identical_vertices() {
    std::unordered_map<std::array<T, 3>, std::uint32_t, CoordinatesHash> index_of;
    index_of.reserve(vertices_.size());
    std::vector<std::uint32_t> new_index(vertices_.size());
    std::vector<Vector3> merged;
    for (std::size_t i = 0; i < vertices_.size(); ++i) {
      const auto [it, inserted] = index_of.try_emplace(
          {vertices_[i][0], vertices_[i][1], vertices_[i][2]}, std::uint32_t(merged.size()));
      if (inserted) merged.push_back(vertices_[i]);
      new_index[i] = it->second;
    }
    vertices_ = std::move(merged);
    for (Triangle& tri : triangles_)
      for (std::uint32_t& v : tri) v = new_index[v];
  }

  // Compressed rows: start[i]..start[i+1] index into list.
  static void fill_rows(std::vector<std::uint32_t>& start, std::vector<std::uint32_t>& list,
                        std::size_t rows, const std::vector<std::array<std::uint32_t, 2>>& pairs) {
    start.assign(rows + 1, 0);
    for (const auto& [row, value] : pairs) ++start[row + 1];
    for (std::size_t i = 0; i < rows; ++i) start[i + 1] += start[i];
    list.resize(pairs.size());
    std::vector<std::uint32_t> next(start.begin(), start.end() - 1);
    for (const auto& [row, value] : pairs) list[next[row]++] = value;
  }

  void build_topology() {
    std::unordered_map<std::uint64_t, std::uint32_t> edge_of;
    std::vector<std::array<std::uint32_t, 2>> edge_triangle, vertex_edge, vertex_triangle;
    triangle_edges_.resize(triangles_.size());
    for (std::uint32_t t = 0; t < triangles_.size(); ++t)
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t u = triangles_[t][k], w = triangles_[t][(k + 1) % 3];
        const Edge edge = {std::min(u, w), std::max(u, w)};
        const auto [it, inserted] = edge_of.try_emplace(
            (std::uint64_t(edge[0]) << 32) | edge[1], std::uint32_t(edges_.size()));
        if (inserted) {
          edges_.push_back(edge);
          vertex_edge.push_back({edge[0], it->second});
          vertex_edge.push_back({edge[1], it->second});
        }
        triangle_edges_[t][k] = it->second;
        edge_triangle.push_back({it->second, t});
        vertex_triangle.push_back({triangles_[t][k], t});
      }
    if (edges_.size() >= max_count)
      throw invalid_argument("triangles", "the mesh has " + std::to_string(edges_.size()) +
                                              " edges: allowed are fewer than 2^30");
    fill_rows(edge_triangle_start_, edge_triangles_, edges_.size(), edge_triangle);
    fill_rows(vertex_edge_start_, vertex_edges_, vertices_.size(), vertex_edge);
    fill_rows(vertex_triangle_start_, vertex_triangles_, vertices_.size(), vertex_triangle);
  }

  std::array<int, 3> cell_of(const Vector3& x) const {
    std::array<int, 3> cell;
    for (int i = 0; i < 3; ++i)  // clamp in floating point: no overflow converting to int
      cell[i] = int(std::clamp(std::floor((x[i] - lower_[i]) / cell_size_), T(0), T(dims_[i] - 1)));
    return cell;
  }

  // Cell size: twice the mean triangle size (fewer cells per triangle, fewer entries to scan
  // for a shot larger than the triangles), enlarged until there are at most 4 cells per triangle.
  void build_grid() {
    lower_ = upper_ = vertices_[triangles_[0][0]];
    T extent_sum = 0;
    triangle_lower_.resize(triangles_.size());
    triangle_upper_.resize(triangles_.size());
    for (std::size_t t = 0; t < triangles_.size(); ++t) {
      Vector3 lo = vertices_[triangles_[t][0]], hi = lo;
      for (const std::uint32_t v : triangles_[t])
        lo = lo.cwiseMin(vertices_[v]), hi = hi.cwiseMax(vertices_[v]);
      triangle_lower_[t] = lo, triangle_upper_[t] = hi;
      lower_ = lower_.cwiseMin(lo), upper_ = upper_.cwiseMax(hi);
      extent_sum += (hi - lo).maxCoeff();
    }
    const Vector3 extent = upper_ - lower_;
    const auto cells_along = [&](int i, T h) { return std::max(T(1), std::ceil(extent[i] / h)); };
    const double max_cells = 4.0 * double(triangles_.size()) + 64.0;
    cell_size_ = T(2) * extent_sum / T(triangles_.size());
    while (double(cells_along(0, cell_size_)) * double(cells_along(1, cell_size_)) *
               double(cells_along(2, cell_size_)) >
           max_cells)
      cell_size_ *= T(1.5);
    for (int i = 0; i < 3; ++i) dims_[i] = int(cells_along(i, cell_size_));

    const std::size_t cell_count = std::size_t(dims_[0]) * dims_[1] * dims_[2];
    triangle_first_cell_.resize(triangles_.size());
    cell_start_.assign(cell_count + 1, 0);
    const auto for_each_cell = [&](std::size_t t, auto&& visit) {
      const std::array<int, 3> lo = cell_of(triangle_lower_[t]), hi = cell_of(triangle_upper_[t]);
      for (int z = lo[2]; z <= hi[2]; ++z)
        for (int y = lo[1]; y <= hi[1]; ++y)
          for (int x = lo[0]; x <= hi[0]; ++x) visit((std::size_t(z) * dims_[1] + y) * dims_[0] + x);
      return lo;
    };
    for (std::size_t t = 0; t < triangles_.size(); ++t)
      triangle_first_cell_[t] = for_each_cell(t, [&](std::size_t cell) { ++cell_start_[cell + 1]; });
    for (std::size_t c = 0; c < cell_count; ++c) cell_start_[c + 1] += cell_start_[c];
    cell_triangles_.resize(cell_start_[cell_count]);
    std::vector<std::size_t> next(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t t = 0; t < triangles_.size(); ++t)
      for_each_cell(t, [&](std::size_t cell) { cell_triangles_[next[cell]++] = std::uint32_t(t); });
  }

  std::uint32_t third_vertex(std::uint32_t t, const Edge& edge) const {
    for (const std::uint32_t v : triangles_[t])
      if (v != edge[0] && v != edge[1]) return v;
    return triangles_[t][0];  // unreachable for a non-degenerate triangle
  }

  // offset = centre - nearest point of the edge. False if a triangle on the edge has a nearer
  // point next to it (moving from the edge into it reduces the distance), or if the centre is
  // behind every triangle on the edge.
  bool edge_is_local_minimum(std::uint32_t e, const Vector3& offset) const {
    const Edge& edge = edges_[e];
    const Vector3& a = vertices_[edge[0]];
    const Vector3 along = vertices_[edge[1]] - a;
    const T tolerance = detail::geometric_tolerance<T>() * offset.norm();
    bool in_front = false;
    for (const std::uint32_t t : edge_triangles(e)) {
      const Vector3 to_third = vertices_[third_vertex(t, edge)] - a;
      const Vector3 into_triangle = to_third - (to_third.dot(along) / along.squaredNorm()) * along;
      if (offset.dot(into_triangle) > tolerance * into_triangle.norm()) return false;
      if (offset.dot(normals_[t]) >= -tolerance) in_front = true;
    }
    return in_front;
  }

  // offset = centre - vertex. The distance has a local minimum at the vertex if no edge leaving
  // it leads closer (then no direction into a triangle does: they are positive combinations).
  bool vertex_is_local_minimum(std::uint32_t v, const Vector3& offset) const {
    const T tolerance = detail::geometric_tolerance<T>() * offset.norm();
    for (std::uint32_t i = vertex_edge_start_[v]; i < vertex_edge_start_[v + 1]; ++i) {
      const Edge& edge = edges_[vertex_edges_[i]];
      const Vector3 along = vertices_[edge[0] == v ? edge[1] : edge[0]] - vertices_[v];
      if (offset.dot(along) > tolerance * along.norm()) return false;
    }
    for (std::uint32_t i = vertex_triangle_start_[v]; i < vertex_triangle_start_[v + 1]; ++i)
      if (offset.dot(normals_[vertex_triangles_[i]]) >= -tolerance) return true;
    return false;
  }

  // Contact at an edge or vertex. If the centre lies straight above one of the triangles
  // around it (offset along its normal), the border belongs to a flat region: the contact is
  // that face's, so a sphere sliding over a flat tessellation keeps touching faces.
  WallContact<T> contact_at_border(const Vector3& centre, T radius, const Vector3& closest,
                                   std::uint32_t t, std::span<const std::uint32_t> around,
                                   std::uint32_t feature) const {
    const Vector3 offset = centre - closest;
    const T distance = offset.norm();
    for (const std::uint32_t f : around) {
      const T s = offset.dot(normals_[f]);
      if (s >= T(0) && (offset - s * normals_[f]).norm() <= detail::geometric_tolerance<T>() * distance)
        return detail::contact_with_face(centre, radius, normals_[f],
                                         normals_[f].dot(centre - vertices_[triangles_[f][0]]),
                                         mesh_feature_id(MeshFeature::face, f));
    }
    return detail::contact_with_point(centre, radius, closest, normals_[t], feature);
  }

  void add_triangle_contact(std::uint32_t t, const Vector3& centre, T radius,
                            std::vector<WallContact<T>>& out, std::size_t first) const {
    using detail::TriangleRegion;
    const Triangle& tri = triangles_[t];
    const auto [closest, region] =
        detail::closest_point_on_triangle(centre, vertices_[tri[0]], vertices_[tri[1]], vertices_[tri[2]]);
    const Vector3 offset = centre - closest;
    if (!(offset.squaredNorm() < radius * radius)) return;
    WallContact<T> contact;
    switch (region) {
      case TriangleRegion::face: {
        const T s = normals_[t].dot(centre - vertices_[tri[0]]);
        if (s < T(0)) return;  // one-sided: behind the face
        contact = detail::contact_with_face(centre, radius, normals_[t], s,
                                            mesh_feature_id(MeshFeature::face, t));
        break;
      }
      case TriangleRegion::edge_ab:
      case TriangleRegion::edge_bc:
      case TriangleRegion::edge_ca: {
        const std::uint32_t e =
            triangle_edges_[t][static_cast<int>(region) - static_cast<int>(TriangleRegion::edge_ab)];
        if (!edge_is_local_minimum(e, offset)) return;
        contact = contact_at_border(centre, radius, closest, t, edge_triangles(e),
                                    mesh_feature_id(MeshFeature::edge, e));
        break;
      }
      default: {
        const std::uint32_t v = tri[static_cast<int>(region)];
        if (!vertex_is_local_minimum(v, offset)) return;
        contact = contact_at_border(
            centre, radius, closest, t,
            {vertex_triangles_.data() + vertex_triangle_start_[v],
             vertex_triangles_.data() + vertex_triangle_start_[v + 1]},
            mesh_feature_id(MeshFeature::vertex, v));
      }
    }
    const T same_point2 = detail::geometric_tolerance<T>() * radius *
                          (detail::geometric_tolerance<T>() * radius);
    for (std::size_t j = first; j < out.size(); ++j) {
      if (out[j].feature == contact.feature) return;
      if ((out[j].point - contact.point).squaredNorm() <= same_point2) {
        if (mesh_feature_kind(contact.feature) > mesh_feature_kind(out[j].feature)) out[j] = contact;
        return;
      }
    }
    out.push_back(contact);
  }

  std::vector<Vector3> vertices_;
  std::vector<Triangle> triangles_;
  std::vector<Vector3> normals_;
  std::vector<Edge> edges_;
  std::vector<Triangle> triangle_edges_;
  std::vector<std::uint32_t> edge_triangle_start_, edge_triangles_;
  std::vector<std::uint32_t> vertex_edge_start_, vertex_edges_;
  std::vector<std::uint32_t> vertex_triangle_start_, vertex_triangles_;
  // Uniform grid over the bounding box [lower_, upper_].
  Vector3 lower_, upper_;
  T cell_size_{};
  std::array<int, 3> dims_{};
  std::vector<std::size_t> cell_start_;
  std::vector<std::uint32_t> cell_triangles_;
  std::vector<std::array<int, 3>> triangle_first_cell_;
  std::vector<Vector3> triangle_lower_, triangle_upper_;  // bounding box of each triangle
};

/// A triangle mesh as a scene's target (scene/simulation.hpp's TargetGeometry): the mesh is
/// shared, so copying scene settings copies a pointer. `gap` is a lower bound of the distance
/// from a sphere to the surface (to the mesh's bounding box), the cheap test that lets the
/// scene skip shots far from the part.
template <class T = double>
class MeshTarget {
public:
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  explicit MeshTarget(TriangleMesh<T> mesh)
      : mesh_(std::make_shared<const TriangleMesh<T>>(std::move(mesh))) {}

  [[nodiscard]] const TriangleMesh<T>& mesh() const noexcept { return *mesh_; }
  [[nodiscard]] T gap(const Vector3& centre, T radius) const {
    return (centre - centre.cwiseMax(mesh_->min_corner()).cwiseMin(mesh_->max_corner())).norm() -
           radius;
  }
  void append_contacts(const Vector3& centre, T radius, std::vector<WallContact<T>>& out) const {
    mesh_->append_contacts(centre, radius, out);
  }

private:
  std::shared_ptr<const TriangleMesh<T>> mesh_;
};

}  // namespace peendem
