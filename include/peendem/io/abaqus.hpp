// peendem/io/abaqus.hpp: DEM impacts to the dynamic part of an Abaqus / CalculiX input deck
// (paper's section 3): one *NSET per impact (the peened-face nodes inside its Hertz contact
// radius), impacts far enough apart grouped into one load *STEP, each *CLOAD spreading the
// recorded peak force over its nodes with the total preserved, an unloading step after each
// load step so the residual state remains; merged with a static part (io/abaqus_mesh.hpp).
// SI units (s, m, N, Pa).
//
// Frame: impacts are given in the FE model's frame, the peened face normal +z (see
// abaqus_mesh.hpp). Distances between spots and from spots to nodes are in-plane (x, y).
//
// Approximations, stated once: a quasi-static load of the peak force stands in for the impact
// (no inertia or strain rate, as in the paper); nodal weights follow the Hertz pressure profile
// p(r) ~ sqrt(1 - r^2/a^2) without tributary-area correction (exact for a uniform grid on the
// face); a contact radius smaller than the node spacing loads the nearest node alone.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <numeric>
#include <optional>
#include <ostream>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "peendem/core/effective.hpp"
#include "peendem/core/error.hpp"
#include "peendem/io/abaqus_mesh.hpp"

namespace peendem {

/// One impact handed to the FE model.
template <class T = double>
struct FemImpact {
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  T time = T(0);                     ///< s; orders impacts that share a spot
  Vector3 point = Vector3::Zero();   ///< contact point on the peened face (m)
  Vector3 force = Vector3::Zero();   ///< peak contact force on the target (N), into it: z < 0
  T contact_radius = T(0);           ///< Hertz contact radius at the peak (m)
};

/// Hertz contact radius at normal force F: a = (3 F R* / (4 E*))^(1/3) = sqrt(R* delta)
/// (Johnson 1985, eq. 4.22).
template <class T>
T hertz_contact_radius(T normal_force, T effective_radius, T effective_youngs_modulus) {
  require_non_negative("normal_force", normal_force);
  require_positive("effective_radius", effective_radius);
  require_positive("effective_youngs_modulus", effective_youngs_modulus);
  return std::cbrt(T(3) * normal_force * effective_radius / (T(4) * effective_youngs_modulus));
}

template <class T>
T hertz_contact_radius(T normal_force, const PairProperties<T>& pair) {
  return hertz_contact_radius(normal_force, pair.effective_radius, pair.effective_youngs_modulus);
}

/// An impact from any record with `time`, `point` and `peak_normal_force` members (e.g.
/// observe's TargetImpact): the force pushes into the target along -outward_normal, the
/// contact radius is Hertz's for the shot-target pair. The point is copied as is: map it to the
/// FE frame first if the target is not the plane z = 0 with normal +z.
template <class T, class Record>
FemImpact<T> fem_impact_from_record(const Record& record, const PairProperties<T>& pair,
                                    const Eigen::Matrix<T, 3, 1>& outward_normal =
                                        Eigen::Matrix<T, 3, 1>::UnitZ()) {
  const T norm = outward_normal.norm();
  require_positive("outward_normal.norm", norm);
  const T force = T(record.peak_normal_force);
  FemImpact<T> impact;
  impact.time = T(record.time);
  impact.point = record.point.template cast<T>();
  impact.force = -force * outward_normal / norm;
  impact.contact_radius = hertz_contact_radius(force, pair);
  return impact;
}

namespace detail {

template <class T>
void require_impacts(const std::vector<FemImpact<T>>& impacts) {
  for (std::size_t i = 0; i < impacts.size(); ++i) {
    const FemImpact<T>& m = impacts[i];
    require_finite("impact.time", m.time);
    for (int c = 0; c < 3; ++c) {
      require_finite("impact.point", m.point[c]);
      require_finite("impact.force", m.force[c]);
    }
    require_positive("impact.contact_radius", m.contact_radius);
  }
}

/// In-plane cell of a 2-D hash grid, packed into one key.
inline std::uint64_t cell_key(std::int64_t i, std::int64_t j) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(i)) << 32) |
         static_cast<std::uint32_t>(j);
}

template <class T>
std::int64_t cell_index(T coordinate, T cell) {
  return static_cast<std::int64_t>(std::floor(coordinate / cell));
}

template <class T>
T planar_distance_squared(const Eigen::Matrix<T, 3, 1>& a, const Eigen::Matrix<T, 3, 1>& b) {
  const T dx = a.x() - b.x(), dy = a.y() - b.y();
  return dx * dx + dy * dy;
}

}  // namespace detail

/// Default separation for `group_impacts`: factor x the largest contact radius. The plastic
/// zone under a Hertz dent reaches about one contact radius around the dent, so spots 4 a
/// apart (factor 4) load material the other barely strains.
template <class T>
T default_separation(const std::vector<FemImpact<T>>& impacts, T factor = T(4)) {
  require_positive("factor", factor);
  T largest = T(0);
  for (const FemImpact<T>& m : impacts) largest = std::max(largest, m.contact_radius);
  return factor * largest;
}

/// Groups impacts into steps: no two impacts of one group closer (in-plane) than
/// `separation_m`; every impact in exactly one group; members of a group in time order.
/// Each impact, taken in time order (ties by index), goes into the first group after every
/// group holding an earlier impact closer than the separation: any two impacts that interact
/// keep their time order across steps, and no group can be taken earlier (so the number of
/// steps is the longest time-ordered chain of interacting impacts, the fewest that keep those
/// orders). A 2-D hash of cell size `separation_m` makes it ~O(N) for spread-out impacts.
/// Deterministic. separation_m = 0 puts every impact in one group.
template <class T>
std::vector<std::vector<std::size_t>> group_impacts(const std::vector<FemImpact<T>>& impacts,
                                                    T separation_m) {
  require_non_negative("separation_m", separation_m);
  detail::require_impacts(impacts);
  std::vector<std::size_t> order(impacts.size());
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return impacts[a].time < impacts[b].time;
  });
  std::vector<std::vector<std::size_t>> groups;
  if (impacts.empty()) return groups;
  if (separation_m == T(0)) return {order};

  struct Cell {
    std::vector<std::size_t> members;
    std::size_t highest_group = 0;
  };
  std::unordered_map<std::uint64_t, Cell> cells;
  std::vector<std::size_t> group_of(impacts.size(), 0);
  const T limit = separation_m * separation_m;
  for (std::size_t i : order) {
    const auto& p = impacts[i].point;
    const std::int64_t ci = detail::cell_index(p.x(), separation_m);
    const std::int64_t cj = detail::cell_index(p.y(), separation_m);
    std::size_t group = 0;  // one past the highest group of an interacting earlier impact
    for (std::int64_t di = -1; di <= 1; ++di)
      for (std::int64_t dj = -1; dj <= 1; ++dj) {
        const auto it = cells.find(detail::cell_key(ci + di, cj + dj));
        if (it == cells.end() || it->second.highest_group + 1 <= group) continue;
        for (std::size_t m : it->second.members)
          if (detail::planar_distance_squared(impacts[m].point, p) < limit)
            group = std::max(group, group_of[m] + 1);
      }
    group_of[i] = group;
    if (group == groups.size()) groups.emplace_back();
    groups[group].push_back(i);
    Cell& cell = cells[detail::cell_key(ci, cj)];
    cell.members.push_back(i);
    cell.highest_group = std::max(cell.highest_group, group);
  }
  return groups;
}

/// How an impact's force is shared among its nodes.
enum class LoadSpread {
  hertz_pressure,  ///< weights sqrt(1 - r^2/a^2) at node distance r (Hertz pressure profile)
  equal,           ///< equal shares
};

/// Which part of the recorded force is applied.
enum class LoadDirection {
  normal,       ///< the z component (along the peened face's normal) only
  full_vector,  ///< x, y and z components
};

/// An in-plane rectangle of the peened face (m).
template <class T = double>
struct PeenedArea {
  T x_min, x_max, y_min, y_max;
  [[nodiscard]] bool contains(T x, T y) const {
    return x >= x_min && x <= x_max && y >= y_min && y <= y_max;
  }
};

template <class T = double>
struct AbaqusExportOptions {
  T separation_m = T(0);  ///< group separation; 0: 4 x the largest load radius
  /// Cap on the mean pressure F / (pi r^2) over a load circle (Pa); 0: no cap. Each impact is
  /// spread over r = max(contact_radius, sqrt(|F| / (pi cap))). Hertz's radius is the elastic
  /// one: once its mean pressure passes ~3 Y (Tabor; Johnson 1985, ch. 6) the real dent is
  /// fully plastic and wider, and nodal loads held on the Hertz circle exceed the limit load of
  /// the FE model (which cannot widen the contact), so its Newton iterations diverge. The
  /// default, 1.5 GPa, is 3 x 500 MPa, the initial yield of ElasticPlasticMaterial::steel().
  T max_mean_pressure_pa = T(1.5e9);
  LoadSpread spread = LoadSpread::hertz_pressure;
  LoadDirection direction = LoadDirection::normal;
  T initial_increment = T(0.1);  ///< first increment of a load step, fraction of the step
  T minimum_increment = T(1e-5);
  int max_increments = 1000;  ///< per step (*STEP, INC=)
  /// Elements whose centroid lies inside (in-plane) get stress output; default: the bounding
  /// rectangle of the impact points.
  std::optional<PeenedArea<T>> peened_area;

  void validate() const {
    require_non_negative("separation_m", separation_m);
    require_non_negative("max_mean_pressure_pa", max_mean_pressure_pa);
    require_in("initial_increment", initial_increment, T(0), bound::open, T(1), bound::closed);
    require_in("minimum_increment", minimum_increment, T(0), bound::open, initial_increment,
               bound::closed);
    require_in("max_increments", max_increments, 1, bound::closed, 1000000, bound::closed);
  }
};

/// The radius an impact's force is spread over (see max_mean_pressure_pa).
template <class T>
T load_radius(const FemImpact<T>& impact, const AbaqusExportOptions<T>& options) {
  if (options.max_mean_pressure_pa == T(0)) return impact.contact_radius;
  const T force = options.direction == LoadDirection::normal ? std::abs(impact.force.z())
                                                              : impact.force.norm();
  return std::max(impact.contact_radius,
                  std::sqrt(force / (std::numbers::pi_v<T> * options.max_mean_pressure_pa)));
}

/// Names the deck uses.
inline constexpr const char* output_element_set = "PEENDEM_PEENED";
inline std::string impact_node_set(std::size_t impact) { return "IMPACT_" + std::to_string(impact); }

/// What `write_abaqus_input` wrote: the groups (load steps, in order), each impact's nodes and
/// per-node force shares, and the elements that get stress output.
template <class T = double>
struct AbaqusExport {
  T separation_m = T(0);
  std::vector<std::vector<std::size_t>> groups;
  std::vector<std::vector<long>> impact_nodes;  ///< node ids per impact, nearest first
  std::vector<std::vector<T>> impact_weights;   ///< shares of the force, summing to 1
  std::vector<T> load_radii;                    ///< per impact (see max_mean_pressure_pa)
  PeenedArea<T> peened_area{};
  std::vector<long> output_elements;  ///< ids in PEENDEM_PEENED
  [[nodiscard]] std::size_t load_steps() const { return groups.size(); }
  [[nodiscard]] std::size_t steps() const { return 2 * groups.size(); }  ///< load + unload
};

namespace detail {

/// Nodes of the peened face in a 2-D hash grid, for contact-radius and nearest-node queries.
template <class T>
class SurfaceGrid {
public:
  SurfaceGrid(const FemMesh<T>& mesh, T cell) : mesh_(mesh), cell_(cell) {
    for (std::size_t n : mesh.surface_nodes) {
      const auto& x = mesh.nodes[n].position;
      const std::int64_t i = cell_index(x.x(), cell_), j = cell_index(x.y(), cell_);
      cells_[cell_key(i, j)].push_back(n);
      if (n == mesh.surface_nodes.front()) lo_i_ = hi_i_ = i, lo_j_ = hi_j_ = j;
      lo_i_ = std::min(lo_i_, i), hi_i_ = std::max(hi_i_, i);
      lo_j_ = std::min(lo_j_, j), hi_j_ = std::max(hi_j_, j);
    }
  }

  /// Surface-node indices within radius (in-plane) of p, nearest first (ties by node id); the
  /// nearest node alone if none is.
  std::vector<std::size_t> within(const Eigen::Matrix<T, 3, 1>& p, T radius) const {
    std::vector<std::pair<T, std::size_t>> found;
    const std::int64_t ci = cell_index(p.x(), cell_), cj = cell_index(p.y(), cell_);
    const std::int64_t reach = static_cast<std::int64_t>(std::ceil(radius / cell_));
    visit(ci - reach, ci + reach, cj - reach, cj + reach, [&](std::size_t n) {
      const T d2 = planar_distance_squared(mesh_.nodes[n].position, p);
      if (d2 <= radius * radius) found.emplace_back(d2, n);
    });
    if (found.empty()) found.push_back(nearest(p, ci, cj));
    std::sort(found.begin(), found.end(), [&](const auto& a, const auto& b) {
      return a.first != b.first ? a.first < b.first : mesh_.nodes[a.second].id < mesh_.nodes[b.second].id;
    });
    std::vector<std::size_t> out;
    for (const auto& f : found) out.push_back(f.second);
    return out;
  }

private:
  template <class F>
  void visit(std::int64_t i0, std::int64_t i1, std::int64_t j0, std::int64_t j1, F&& f) const {
    for (std::int64_t i = std::max(i0, lo_i_); i <= std::min(i1, hi_i_); ++i)
      for (std::int64_t j = std::max(j0, lo_j_); j <= std::min(j1, hi_j_); ++j) {
        const auto it = cells_.find(cell_key(i, j));
        if (it != cells_.end())
          for (std::size_t n : it->second) f(n);
      }
  }

  /// Rings of cells around (ci, cj) until no closer node can remain.
  std::pair<T, std::size_t> nearest(const Eigen::Matrix<T, 3, 1>& p, std::int64_t ci,
                                    std::int64_t cj) const {
    std::pair<T, std::size_t> best{std::numeric_limits<T>::infinity(), 0};
    const std::int64_t max_ring = std::max({std::abs(ci - lo_i_), std::abs(ci - hi_i_),
                                            std::abs(cj - lo_j_), std::abs(cj - hi_j_)});
    for (std::int64_t ring = 0; ring <= max_ring; ++ring) {
      if (ring >= 1 && T(ring - 1) * cell_ > std::sqrt(best.first)) break;
      visit(ci - ring, ci + ring, cj - ring, cj + ring, [&](std::size_t n) {
        const T d2 = planar_distance_squared(mesh_.nodes[n].position, p);
        if (d2 < best.first || (d2 == best.first && mesh_.nodes[n].id < mesh_.nodes[best.second].id))
          best = {d2, n};
      });
    }
    return best;
  }

  const FemMesh<T>& mesh_;
  T cell_;
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> cells_;
  std::int64_t lo_i_ = 0, hi_i_ = 0, lo_j_ = 0, hi_j_ = 0;
};

inline void write_id_list(std::ostream& out, const std::vector<long>& ids) {
  for (std::size_t i = 0; i < ids.size(); ++i)
    out << ids[i] << (i + 1 == ids.size() ? "\n" : (i % 16 == 15 ? ",\n" : ", "));
}

}  // namespace detail

/// Writes the whole deck: the static model's text, one *NSET per impact, the output *ELSET,
/// then per group a load step (*STEP, NLGEOM / *STATIC / *CLOAD) and an unloading step
/// (*CLOAD, OP=NEW), the last one requesting *EL PRINT of S for PEENDEM_PEENED. Loads of
/// impacts in one step on the same node and direction are summed into one line. Text is
/// deterministic (fixed formatting, fixed order).
template <class T>
AbaqusExport<T> write_abaqus_input(std::ostream& out, const StaticModel<T>& model,
                                   const std::vector<FemImpact<T>>& impacts,
                                   const AbaqusExportOptions<T>& options = {}) {
  options.validate();
  detail::require_impacts(impacts);
  if (impacts.empty())
    throw invalid_argument("impacts", "impacts has 0 records; allowed: at least one impact");
  const FemMesh<T>& mesh = model.mesh;
  if (mesh.surface_nodes.empty())
    throw invalid_argument("mesh.surface_nodes", "mesh.surface_nodes is empty; allowed: at "
                                                 "least one node on the peened face");
  AbaqusExport<T> result;
  T largest_radius = T(0);
  for (const FemImpact<T>& m : impacts) {
    result.load_radii.push_back(load_radius(m, options));
    largest_radius = std::max(largest_radius, result.load_radii.back());
  }
  result.separation_m = options.separation_m > T(0) ? options.separation_m : T(4) * largest_radius;
  result.groups = group_impacts(impacts, result.separation_m);

  // Node sets and weights. Grid cell ~ the larger of the load radius and the node spacing.
  T x_lo = std::numeric_limits<T>::infinity(), x_hi = -x_lo, y_lo = x_lo, y_hi = -x_lo;
  for (std::size_t n : mesh.surface_nodes) {
    const auto& x = mesh.nodes[n].position;
    x_lo = std::min(x_lo, x.x()), x_hi = std::max(x_hi, x.x());
    y_lo = std::min(y_lo, x.y()), y_hi = std::max(y_hi, x.y());
  }
  const T spacing = std::sqrt(std::max((x_hi - x_lo) * (y_hi - y_lo), T(0)) /
                              T(mesh.surface_nodes.size()));
  const detail::SurfaceGrid<T> grid(mesh, std::max(largest_radius, spacing));
  for (std::size_t i = 0; i < impacts.size(); ++i) {  // a spot off the face: a frame mistake
    const auto& p = impacts[i].point;
    const T margin = result.load_radii[i];
    if (p.x() < x_lo - margin || p.x() > x_hi + margin || p.y() < y_lo - margin ||
        p.y() > y_hi + margin)
      throw invalid_argument(
          "impact.point", "impact.point of impact " + std::to_string(i) + " = (" +
                              detail::format_value(p.x()) + ", " + detail::format_value(p.y()) +
                              ") is outside the allowed range: the peened face [" +
                              detail::format_value(x_lo) + ", " + detail::format_value(x_hi) +
                              "] x [" + detail::format_value(y_lo) + ", " +
                              detail::format_value(y_hi) + "] widened by the load radius");
  }
  for (std::size_t i = 0; i < impacts.size(); ++i) {
    const FemImpact<T>& m = impacts[i];
    const T radius = result.load_radii[i];
    const std::vector<std::size_t> nodes = grid.within(m.point, radius);
    std::vector<long> ids;
    std::vector<T> weights;
    T sum = T(0);
    for (std::size_t n : nodes) {
      ids.push_back(mesh.nodes[n].id);
      const T r2 = detail::planar_distance_squared(mesh.nodes[n].position, m.point);
      const T w = options.spread == LoadSpread::equal
                      ? T(1)
                      : std::sqrt(std::max(T(0), T(1) - r2 / (radius * radius)));
      weights.push_back(w);
      sum += w;
    }
    if (!(sum > T(0))) std::fill(weights.begin(), weights.end(), T(1)), sum = T(weights.size());
    for (T& w : weights) w /= sum;
    result.impact_nodes.push_back(std::move(ids));
    result.impact_weights.push_back(std::move(weights));
  }

  // Output elements: centroid inside the peened area; if none, the column nearest its centre.
  if (options.peened_area) {
    result.peened_area = *options.peened_area;
  } else {
    result.peened_area = {impacts[0].point.x(), impacts[0].point.x(), impacts[0].point.y(),
                          impacts[0].point.y()};
    for (const FemImpact<T>& m : impacts) {
      result.peened_area.x_min = std::min(result.peened_area.x_min, m.point.x());
      result.peened_area.x_max = std::max(result.peened_area.x_max, m.point.x());
      result.peened_area.y_min = std::min(result.peened_area.y_min, m.point.y());
      result.peened_area.y_max = std::max(result.peened_area.y_max, m.point.y());
    }
  }
  const auto centroids = mesh.element_centroids();
  for (std::size_t e = 0; e < centroids.size(); ++e)
    if (result.peened_area.contains(centroids[e].x(), centroids[e].y()))
      result.output_elements.push_back(mesh.elements[e].id);
  if (result.output_elements.empty() && !centroids.empty()) {
    const PeenedArea<T>& a = result.peened_area;
    const Eigen::Matrix<T, 3, 1> centre((a.x_min + a.x_max) / T(2), (a.y_min + a.y_max) / T(2), T(0));
    T closest = std::numeric_limits<T>::infinity();
    for (const auto& c : centroids) closest = std::min(closest, detail::planar_distance_squared(c, centre));
    for (std::size_t e = 0; e < centroids.size(); ++e)
      if (detail::planar_distance_squared(centroids[e], centre) <= closest * (T(1) + T(1e-9)))
        result.output_elements.push_back(mesh.elements[e].id);
  }

  out << model.text;
  out << "** peendem: " << impacts.size() << " impacts in " << result.groups.size()
      << " load steps (separation " << detail::fem_number(double(result.separation_m)) << " m)\n";
  for (std::size_t i = 0; i < impacts.size(); ++i) {
    out << "*NSET, NSET=" << impact_node_set(i) << "\n";
    detail::write_id_list(out, result.impact_nodes[i]);
  }
  if (!result.output_elements.empty()) {
    out << "*ELSET, ELSET=" << output_element_set << "\n";
    detail::write_id_list(out, result.output_elements);
  }
  const auto write_static = [&](T initial) {
    out << "*STATIC\n" << detail::fem_number(double(initial)) << ", 1., "
        << detail::fem_number(double(std::min(options.minimum_increment, initial))) << ", 1.\n";
  };
  for (std::size_t g = 0; g < result.groups.size(); ++g) {
    const auto& group = result.groups[g];
    out << "** peendem group " << g + 1 << " of " << result.groups.size() << ": " << group.size()
        << " impacts, t = " << detail::fem_number(double(impacts[group.front()].time)) << " to "
        << detail::fem_number(double(impacts[group.back()].time)) << " s\n";
    out << "*STEP, NLGEOM, INC=" << options.max_increments << "\n";
    write_static(options.initial_increment);
    // Sum shares per (node, direction) in first-appearance order; the last share of each
    // impact component is the remainder, so the shares add up to the component.
    std::vector<std::pair<std::pair<long, int>, T>> loads;
    std::unordered_map<std::uint64_t, std::size_t> slot;
    for (std::size_t i : group) {
      const auto& ids = result.impact_nodes[i];
      const auto& w = result.impact_weights[i];
      for (int c = options.direction == LoadDirection::normal ? 2 : 0; c < 3; ++c) {
        const T component = impacts[i].force[c];
        if (component == T(0)) continue;
        T given = T(0);
        for (std::size_t k = 0; k < ids.size(); ++k) {
          const T share = k + 1 == ids.size() ? component - given : component * w[k];
          given += share;
          const std::uint64_t key = static_cast<std::uint64_t>(ids[k]) * 4 + std::uint64_t(c);
          const auto [it, fresh] = slot.emplace(key, loads.size());
          if (fresh)
            loads.push_back({{ids[k], c + 1}, share});
          else
            loads[it->second].second += share;
        }
      }
    }
    out << "*CLOAD\n";
    for (const auto& [where, value] : loads)
      out << where.first << ", " << where.second << ", " << detail::fem_number(double(value)) << "\n";
    out << "*END STEP\n** peendem unloading after group " << g + 1 << "\n*STEP, NLGEOM, INC="
        << options.max_increments << "\n";
    write_static(T(1));
    out << "*CLOAD, OP=NEW\n";
    if (g + 1 == result.groups.size() && !result.output_elements.empty())
      out << "*EL PRINT, ELSET=" << output_element_set << "\nS\n";
    out << "*END STEP\n";
  }
  return result;
}

}  // namespace peendem
