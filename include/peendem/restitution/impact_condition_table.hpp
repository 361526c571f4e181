// peendem/restitution/impact_condition_table.hpp: CoR tabulated over impact speed (m/s) and
// impact angle (deg from the surface, 90 = normal), optionally one table per impact number.
//
// The paper (sec. 1) notes that the CoR depends on impact speed and angle and "should be
// determined for a set of values"; it does not give such a set, so the values come from the
// user (FE runs, experiments). Between nodes the CoR is bilinear in (speed, angle); outside
// the axes it is clamped to the edge value, so no extrapolation beyond the data.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "peendem/core/error.hpp"
#include "peendem/restitution/impact_info.hpp"

namespace peendem {

template <class T = double>
class ImpactConditionTable {
public:
  static constexpr bool needs_spot_count = false;
  static constexpr bool needs_impact_conditions = true;

  /// Values are speed-major: value[i * impact_angles.size() + j] belongs to impact_speeds[i]
  /// and impact_angles[j]. An axis may hold one node (the CoR is then constant along it). An
  /// empty tangential table means "same as normal". Throws peendem::invalid_argument naming
  /// the axis or table that is empty, not strictly increasing, of the wrong size or outside
  /// (0, 1].
  ImpactConditionTable(std::vector<T> impact_speeds, std::vector<T> impact_angles,
                       std::vector<T> normal_values, std::vector<T> tangential_values = {})
      : speeds_(std::move(impact_speeds)),
        angles_(std::move(impact_angles)),
        normal_(std::move(normal_values)),
        tangential_(std::move(tangential_values)) {
    check_axis("impact_speeds", speeds_);
    check_axis("impact_angles", angles_);
    if (tangential_.empty()) tangential_ = normal_;
    check_values("normal_values", normal_);
    check_values("tangential_values", tangential_);
  }

  [[nodiscard]] T normal(const ImpactInfo<T>& impact) const { return lookup(normal_, impact); }
  [[nodiscard]] T tangential(const ImpactInfo<T>& impact) const {
    return lookup(tangential_, impact);
  }
  [[nodiscard]] const std::vector<T>& impact_speeds() const noexcept { return speeds_; }
  [[nodiscard]] const std::vector<T>& impact_angles() const noexcept { return angles_; }

private:
  struct Bracket {
    std::size_t index;  // lower node
    T weight;           // of the upper node, in [0, 1]
  };

  static void check_axis(const char* name, const std::vector<T>& axis) {
    if (axis.empty()) throw invalid_argument(name, std::string(name) + " is empty");
    for (std::size_t k = 0; k < axis.size(); ++k) {
      require_finite(std::string(name) + "[" + std::to_string(k) + "]", axis[k]);
      if (k > 0 && !(axis[k] > axis[k - 1]))
        throw invalid_argument(name, std::string(name) + " must be strictly increasing: " +
                                         name + "[" + std::to_string(k) + "] = " +
                                         detail::format_value(axis[k]) + " follows " +
                                         detail::format_value(axis[k - 1]));
    }
  }
  void check_values(const char* name, const std::vector<T>& values) const {
    const std::size_t expected = speeds_.size() * angles_.size();
    if (values.size() != expected)
      throw invalid_argument(name, std::string(name) + " holds " + std::to_string(values.size()) +
                                       " values; impact_speeds x impact_angles needs " +
                                       std::to_string(expected));
    for (std::size_t k = 0; k < values.size(); ++k)
      require_restitution(std::string(name) + "[" + std::to_string(k) + "]", values[k]);
  }

  static Bracket bracket(const std::vector<T>& axis, T x) {
    if (axis.size() == 1 || !(x > axis.front())) return {0, T(0)};
    if (!(x < axis.back())) return {axis.size() - 2, T(1)};
    const auto upper = std::upper_bound(axis.begin(), axis.end(), x);
    const std::size_t i = static_cast<std::size_t>(upper - axis.begin()) - 1;
    return {i, (x - axis[i]) / (axis[i + 1] - axis[i])};
  }

  T lookup(const std::vector<T>& values, const ImpactInfo<T>& impact) const {
    if (!std::isfinite(impact.impact_speed) || !std::isfinite(impact.impact_angle))
      throw simulation_error("ImpactConditionTable: impact speed " +
                             detail::format_value(impact.impact_speed) + " m/s or angle " +
                             detail::format_value(impact.impact_angle) + " deg is not finite");
    const Bracket s = bracket(speeds_, impact.impact_speed);
    const Bracket a = bracket(angles_, impact.impact_angle);
    const std::size_t n = angles_.size();
    const std::size_t s1 = speeds_.size() > 1 ? s.index + 1 : s.index;
    const std::size_t a1 = n > 1 ? a.index + 1 : a.index;
    const T low = (T(1) - a.weight) * values[s.index * n + a.index] + a.weight * values[s.index * n + a1];
    const T high = (T(1) - a.weight) * values[s1 * n + a.index] + a.weight * values[s1 * n + a1];
    return (T(1) - s.weight) * low + s.weight * high;
  }

  std::vector<T> speeds_, angles_, normal_, tangential_;
};

/// One ImpactConditionTable per impact number at the spot: tables[k] for impact no. k+1, the
/// last for all later impacts.
template <class T = double>
class ImpactConditionTableByCount {
public:
  static constexpr bool needs_spot_count = true;
  static constexpr bool needs_impact_conditions = true;

  explicit ImpactConditionTableByCount(std::vector<ImpactConditionTable<T>> tables)
      : tables_(std::move(tables)) {
    if (tables_.empty())
      throw invalid_argument("tables", "tables is empty; it needs at least one table");
  }

  [[nodiscard]] T normal(const ImpactInfo<T>& impact) const { return table(impact).normal(impact); }
  [[nodiscard]] T tangential(const ImpactInfo<T>& impact) const {
    return table(impact).tangential(impact);
  }
  [[nodiscard]] std::size_t size() const noexcept { return tables_.size(); }

private:
  const ImpactConditionTable<T>& table(const ImpactInfo<T>& impact) const noexcept {
    return tables_[std::min<std::size_t>(impact.spot_count, tables_.size() - 1)];
  }

  std::vector<ImpactConditionTable<T>> tables_;
};

}  // namespace peendem
