// peendem/io/abaqus_mesh.hpp: the static part of an FE model of the peened target, for
// Abaqus / CalculiX input: either a structured C3D8 block peendem generates (graded toward the
// peened face, elastic-plastic steel, fixed base) or a user's own static input file, read for
// its nodes and elements. SI units (m, Pa).
//
// Frame: the peened face is the top of the model, normal +z. For the generated block it is the
// plane z = 0 with the block below it (z in [-depth, 0]); in a user's file it is the plane of
// the nodes with the largest z.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <istream>
#include <iterator>
#include <ostream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "peendem/core/error.hpp"
#include "peendem/io/abaqus_parse.hpp"

namespace peendem {

namespace detail {
/// Fixed scientific text with 13 significant digits: CalculiX reads real fields of at most
/// 20 characters (e.g. "-1.234567890123e-04" has 19), and the text is the same on every
/// platform and locale (std::to_chars).
inline std::string fem_number(double value) {
  char buffer[40];
  const auto r = std::to_chars(buffer, buffer + sizeof buffer, value == 0.0 ? 0.0 : value,
                               std::chars_format::scientific, 12);
  return std::string(buffer, r.ptr);
}
}  // namespace detail

/// Isotropic elastic-plastic material with isotropic hardening for *ELASTIC / *PLASTIC.
/// The hardening table lists (yield stress (Pa), equivalent plastic strain (-)) rows: the first
/// at strain 0, strains increasing, stresses non-decreasing (beyond the last row the solver
/// keeps the last stress: perfect plasticity).
template <class T = double>
class ElasticPlasticMaterial {
public:
  struct HardeningPoint {
    T yield_stress;
    T plastic_strain;
  };

  ElasticPlasticMaterial(T youngs_modulus, T poisson_ratio, std::vector<HardeningPoint> hardening)
      : youngs_modulus_(youngs_modulus), poisson_ratio_(poisson_ratio),
        hardening_(std::move(hardening)) {
    require_positive("youngs_modulus", youngs_modulus);
    require_in("poisson_ratio", poisson_ratio, T(-1), bound::open, T(0.5), bound::open);
    if (hardening_.empty())
      throw invalid_argument("hardening", "hardening = {} (no rows) is outside the allowed "
                                          "range: at least one row (yield stress, strain 0)");
    require_in("hardening[0].plastic_strain", hardening_[0].plastic_strain, T(0), bound::closed,
               T(0), bound::closed);
    for (std::size_t i = 0; i < hardening_.size(); ++i) {
      require_positive("hardening.yield_stress", hardening_[i].yield_stress);
      if (i == 0) continue;
      require_in("hardening.plastic_strain", hardening_[i].plastic_strain,
                 hardening_[i - 1].plastic_strain, bound::open, T(INFINITY), bound::open);
      require_in("hardening.yield_stress", hardening_[i].yield_stress,
                 hardening_[i - 1].yield_stress, bound::closed, T(INFINITY), bound::open);
    }
  }

  /// Steel: E = 200 GPa, nu = 0.3, yield 500 MPa hardening linearly to 800 MPa at 10 % plastic
  /// strain (a generic peening-steel curve, not a measured one).
  static ElasticPlasticMaterial steel() {
    return ElasticPlasticMaterial(T(200e9), T(0.3), {{T(500e6), T(0)}, {T(800e6), T(0.1)}});
  }

  [[nodiscard]] T youngs_modulus() const noexcept { return youngs_modulus_; }
  [[nodiscard]] T poisson_ratio() const noexcept { return poisson_ratio_; }
  [[nodiscard]] const std::vector<HardeningPoint>& hardening() const noexcept { return hardening_; }

  /// *MATERIAL, *ELASTIC and *PLASTIC blocks.
  void write(std::ostream& out, const std::string& name) const {
    out << "*MATERIAL, NAME=" << name << "\n*ELASTIC\n"
        << detail::fem_number(double(youngs_modulus_)) << ", "
        << detail::fem_number(double(poisson_ratio_)) << "\n*PLASTIC\n";
    for (const HardeningPoint& p : hardening_)
      out << detail::fem_number(double(p.yield_stress)) << ", "
          << detail::fem_number(double(p.plastic_strain)) << "\n";
  }

private:
  T youngs_modulus_, poisson_ratio_;
  std::vector<HardeningPoint> hardening_;
};

/// How the generated block's base (z = -depth) is held.
enum class BaseSupport {
  /// z fixed on the whole base, x and y only where rigid in-plane motion must be stopped (one
  /// corner in x and y, the next corner along x in y): the base carries no in-plane force, so
  /// the in-plane residual stress balances within each cross-section, as in a free part
  /// (compressive near the peened face, tensile deeper).
  roller,
  /// x, y and z fixed on the whole base: the base can carry in-plane force, as a part bonded
  /// to a rigid foundation.
  clamped,
};

/// A rectangular block target, top face z = 0 centred on (center_x, center_y), depth below.
/// Layer thicknesses grow geometrically from the top: t_k = t_0 r^k (k = 0 at the peened face),
/// r = grading_ratio >= 1, so the thin layers resolve the stress gradient under the dents.
template <class T = double>
struct BlockTarget {
  T length_x = T(2e-3);  ///< m
  T length_y = T(2e-3);  ///< m
  T depth = T(1e-3);     ///< m
  int elements_x = 10;
  int elements_y = 10;
  int elements_z = 8;
  T grading_ratio = T(1.25);  ///< thickness of layer k+1 over layer k (1 = uniform)
  T center_x = T(0);          ///< m
  T center_y = T(0);          ///< m
  BaseSupport base_support = BaseSupport::roller;

  void validate() const {
    require_positive("length_x", length_x);
    require_positive("length_y", length_y);
    require_positive("depth", depth);
    require_in("elements_x", elements_x, 1, bound::closed, 1000, bound::closed);
    require_in("elements_y", elements_y, 1, bound::closed, 1000, bound::closed);
    require_in("elements_z", elements_z, 1, bound::closed, 1000, bound::closed);
    require_in("grading_ratio", grading_ratio, T(1), bound::closed, T(10), bound::closed);
    require_finite("center_x", center_x);
    require_finite("center_y", center_y);
  }

  /// Layer thicknesses from the top, summing to depth: t_0 = depth (r - 1) / (r^n - 1).
  [[nodiscard]] std::vector<T> layer_thicknesses() const {
    validate();
    std::vector<T> t(static_cast<std::size_t>(elements_z));
    const T r = grading_ratio;
    const T first = r == T(1) ? depth / T(elements_z)
                              : depth * (r - T(1)) / (std::pow(r, T(elements_z)) - T(1));
    for (int k = 0; k < elements_z; ++k) t[static_cast<std::size_t>(k)] = first * std::pow(r, T(k));
    return t;
  }
};

/// Nodes and elements of the target model, and the nodes of its peened face.
template <class T = double>
struct FemMesh {
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  struct Node {
    long id;
    Vector3 position;
  };
  std::vector<Node> nodes;
  std::vector<AbaqusElement> elements;
  std::vector<std::size_t> surface_nodes;  ///< indices into `nodes` of the peened face
  T surface_z = T(0);                       ///< z of the peened face (m)

  /// Centroids of all elements, in element order.
  [[nodiscard]] std::vector<Vector3> element_centroids() const {
    long lo = nodes.empty() ? 0 : nodes.front().id, hi = lo;
    for (const Node& n : nodes) lo = std::min(lo, n.id), hi = std::max(hi, n.id);
    std::vector<std::size_t> index(static_cast<std::size_t>(hi - lo + 1), nodes.size());
    for (std::size_t i = 0; i < nodes.size(); ++i) index[static_cast<std::size_t>(nodes[i].id - lo)] = i;
    std::vector<Vector3> out;
    out.reserve(elements.size());
    for (const AbaqusElement& e : elements) {
      Vector3 c = Vector3::Zero();
      for (long id : e.nodes) {
        if (id < lo || id > hi || index[static_cast<std::size_t>(id - lo)] == nodes.size())
          throw invalid_argument("element.nodes", "element " + std::to_string(e.id) +
                                                      " names node " + std::to_string(id) +
                                                      ", which the mesh does not define");
        c += nodes[index[static_cast<std::size_t>(id - lo)]].position;
      }
      out.push_back(c / T(e.nodes.size()));
    }
    return out;
  }
};

/// The static part of the deck (text written before the steps) and the mesh it defines.
template <class T = double>
struct StaticModel {
  FemMesh<T> mesh;
  std::string text;  ///< *HEADING ... *BOUNDARY: everything before the first *STEP
};

/// Node sets the generated block defines (and the dynamic part refers to).
inline constexpr const char* block_all_elements = "PEENDEM_ALL";
inline constexpr const char* block_top_nodes = "PEENDEM_TOP";
inline constexpr const char* block_base_nodes = "PEENDEM_BASE";

/// The structured block: nodes numbered x fastest, then y, then z from the top (node 1 at the
/// top corner (min x, min y)); C3D8 elements with positive Jacobians (nodes 1-4 the lower face
/// counter-clockwise seen from +z, 5-8 above them); the base held as `block.base_support`.
template <class T = double>
StaticModel<T> block_static_model(
    const BlockTarget<T>& block,
    const ElasticPlasticMaterial<T>& material = ElasticPlasticMaterial<T>::steel()) {
  block.validate();
  const std::vector<T> thickness = block.layer_thicknesses();
  const int nx = block.elements_x + 1, ny = block.elements_y + 1, nz = block.elements_z + 1;
  std::vector<T> z(static_cast<std::size_t>(nz), T(0));
  for (int k = 1; k < nz; ++k)
    z[static_cast<std::size_t>(k)] = z[static_cast<std::size_t>(k - 1)] - thickness[static_cast<std::size_t>(k - 1)];
  z.back() = -block.depth;  // exact base despite rounding
  const auto node_id = [&](int i, int j, int k) { return 1L + i + long(nx) * (j + long(ny) * k); };

  StaticModel<T> model;
  FemMesh<T>& mesh = model.mesh;
  mesh.surface_z = T(0);
  const T x0 = block.center_x - block.length_x / T(2), y0 = block.center_y - block.length_y / T(2);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        // x = x0 + L i / n keeps the far face exact and the spacing uniform.
        const T x = i == nx - 1 ? x0 + block.length_x : x0 + block.length_x * T(i) / T(nx - 1);
        const T y = j == ny - 1 ? y0 + block.length_y : y0 + block.length_y * T(j) / T(ny - 1);
        if (k == 0) mesh.surface_nodes.push_back(mesh.nodes.size());
        mesh.nodes.push_back({node_id(i, j, k), {x, y, z[static_cast<std::size_t>(k)]}});
      }
  long element = 1;
  for (int k = 0; k + 1 < nz; ++k)
    for (int j = 0; j + 1 < ny; ++j)
      for (int i = 0; i + 1 < nx; ++i) {
        const int lo = k + 1, hi = k;  // layer k spans node planes k (top) and k + 1 (below)
        mesh.elements.push_back(
            {element++, "C3D8",
             {node_id(i, j, lo), node_id(i + 1, j, lo), node_id(i + 1, j + 1, lo),
              node_id(i, j + 1, lo), node_id(i, j, hi), node_id(i + 1, j, hi),
              node_id(i + 1, j + 1, hi), node_id(i, j + 1, hi)}});
      }

  std::ostringstream out;
  out << "*HEADING\npeendem block target " << detail::fem_number(double(block.length_x)) << " x "
      << detail::fem_number(double(block.length_y)) << " x " << detail::fem_number(double(block.depth))
      << " m, " << block.elements_x << " x " << block.elements_y << " x " << block.elements_z
      << " C3D8, grading " << detail::fem_number(double(block.grading_ratio)) << "\n*NODE\n";
  for (const auto& n : mesh.nodes)
    out << n.id << ", " << detail::fem_number(double(n.position.x())) << ", "
        << detail::fem_number(double(n.position.y())) << ", "
        << detail::fem_number(double(n.position.z())) << "\n";
  out << "*ELEMENT, TYPE=C3D8, ELSET=" << block_all_elements << "\n";
  for (const AbaqusElement& e : mesh.elements) {
    out << e.id;
    for (long id : e.nodes) out << ", " << id;
    out << "\n";
  }
  const auto write_generate = [&](const char* name, long first, long last) {
    out << "*NSET, NSET=" << name << ", GENERATE\n" << first << ", " << last << ", 1\n";
  };
  write_generate(block_top_nodes, node_id(0, 0, 0), node_id(nx - 1, ny - 1, 0));
  write_generate(block_base_nodes, node_id(0, 0, nz - 1), node_id(nx - 1, ny - 1, nz - 1));
  material.write(out, "PEENDEM_STEEL");
  out << "*SOLID SECTION, ELSET=" << block_all_elements << ", MATERIAL=PEENDEM_STEEL\n"
      << "*BOUNDARY\n";
  if (block.base_support == BaseSupport::clamped)
    out << block_base_nodes << ", 1, 3\n";
  else
    out << block_base_nodes << ", 3, 3\n"
        << node_id(0, 0, nz - 1) << ", 1, 2\n"
        << node_id(nx - 1, 0, nz - 1) << ", 2, 2\n";
  model.text = out.str();
  return model;
}

/// A user's static input (mesh, material, sections, boundary conditions; no *STEP, no
/// *INCLUDE): its text is kept verbatim and its nodes and elements are read. The peened face is
/// the set of nodes within `surface_tolerance` (m) of the largest node z.
template <class T = double>
StaticModel<T> user_static_model(std::istream& in, T surface_tolerance) {
  require_positive("surface_tolerance", surface_tolerance);
  StaticModel<T> model;
  model.text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  if (!model.text.empty() && model.text.back() != '\n') model.text += '\n';
  std::istringstream text(model.text);
  const AbaqusDeck deck = parse_abaqus_input(text);
  if (!deck.steps.empty())
    throw invalid_argument("static_input", "static_input has " + std::to_string(deck.steps.size()) +
                                               " *STEP blocks; allowed: none (model data only, "
                                               "peendem appends the steps)");
  for (const std::string& k : deck.model_keywords)
    if (k == "INCLUDE")
      throw invalid_argument("static_input", "static_input uses *INCLUDE; allowed: one file "
                                             "with the *NODE blocks inline");
  if (deck.nodes.empty())
    throw invalid_argument("static_input", "static_input has no *NODE data; allowed: a mesh "
                                           "with at least one node");
  FemMesh<T>& mesh = model.mesh;
  T top = -T(INFINITY);
  for (const auto& [id, x] : deck.nodes) {
    mesh.nodes.push_back({id, x.template cast<T>()});
    top = std::max(top, T(x.z()));
  }
  mesh.surface_z = top;
  for (std::size_t i = 0; i < mesh.nodes.size(); ++i)
    if (std::abs(mesh.nodes[i].position.z() - top) <= surface_tolerance) mesh.surface_nodes.push_back(i);
  mesh.elements = deck.elements;
  return model;
}

}  // namespace peendem
