// peendem/io/coverage.hpp: peening coverage, the fraction of the peened area inside at least
// one dent, against time, and the dent-count map, as CSV. SI units (m, s, N).
//
// The peened area is a rectangle of the target surface in coordinates (u, v) = ((p - origin).
// u_axis, (p - origin).v_axis), rasterised into square cells; a dent (a disc of the Hertz
// contact radius at the impact's peak normal force) covers the cells whose centres it holds.
// The raster error in the covered fraction is of order cell / dent radius. For a uniform random
// stream of N dents of radius a on area A (edge effects aside) the expected coverage is Avrami's
// C = 1 - exp(-pi a^2 N / A) (Kirk & Abyaneh 1995, "Theoretical basis of shot peening coverage
// control", The Shot Peener 9(2)).
#pragma once

#include <Eigen/Core>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <ostream>
#include <utility>
#include <vector>

#include "peendem/core/effective.hpp"
#include "peendem/core/detail/write_number.hpp"
#include "peendem/core/error.hpp"
#include "peendem/io/abaqus.hpp"
#include "peendem/observe/events.hpp"

namespace peendem {

/// Dent counts on a raster of the peened rectangle [u_min, u_max] x [v_min, v_max].
template <class T = double>
class CoverageMap {
public:
  CoverageMap(T u_min, T u_max, T v_min, T v_max, T cell_size)
      : u_min_(u_min), v_min_(v_min), cell_(cell_size) {
    require_finite("u_min", u_min);
    require_finite("v_min", v_min);
    require_in("u_max", u_max, u_min, bound::open, T(INFINITY), bound::open);
    require_in("v_max", v_max, v_min, bound::open, T(INFINITY), bound::open);
    require_positive("cell_size", cell_size);
    const T nu = std::ceil((u_max - u_min) / cell_size), nv = std::ceil((v_max - v_min) / cell_size);
    require_in("cells", nu * nv, T(1), bound::closed, T(1e8), bound::closed);
    cells_u_ = static_cast<std::size_t>(nu), cells_v_ = static_cast<std::size_t>(nv);
    counts_.assign(cells_u_ * cells_v_, 0);
  }

  /// Marks the cells whose centres lie within `radius` of (u, v) (any part may be outside).
  void add_dent(T u, T v, T radius) {
    require_finite("u", u);
    require_finite("v", v);
    require_non_negative("radius", radius);
    ++dents_;
    const auto range = [&](T centre, T lo, std::size_t n, std::size_t& first, std::size_t& last) {
      const T a = std::floor((centre - radius - lo) / cell_), b = std::floor((centre + radius - lo) / cell_);
      if (b < T(0) || a >= T(n)) return false;
      first = a < T(0) ? 0 : static_cast<std::size_t>(a);
      last = b >= T(n) ? n - 1 : static_cast<std::size_t>(b);
      return true;
    };
    std::size_t i0, i1, j0, j1;
    if (!range(u, u_min_, cells_u_, i0, i1) || !range(v, v_min_, cells_v_, j0, j1)) return;
    // Along a row du grows with i (rounding keeps that), so the cells the test keeps are one
    // run: its ends are found from the chord, one cell wider on each side, then moved inwards
    // to where the per-cell test first holds. The run's cells are counted without a test.
    const T centre_i = (u - u_min_) / cell_ - T(0.5);
    const auto index_at = [&](T i_real) {
      return i_real <= T(i0) ? i0 : i_real >= T(i1) ? i1 : static_cast<std::size_t>(i_real);
    };
    for (std::size_t j = j0; j <= j1; ++j) {
      const T dv = v_min_ + (T(j) + T(0.5)) * cell_ - v;
      const auto inside = [&](std::size_t i) {
        const T du = u_min_ + (T(i) + T(0.5)) * cell_ - u;
        return !(du * du + dv * dv > radius * radius);
      };
      const T half_chord = std::sqrt(std::max(T(0), radius * radius - dv * dv)) / cell_;
      std::size_t first = index_at(std::floor(centre_i - half_chord) - T(1));
      std::size_t last = index_at(std::ceil(centre_i + half_chord) + T(1));
      while (first <= last && !inside(first)) ++first;
      while (last > first && !inside(last)) --last;
      if (first > last) continue;
      std::uint32_t* row = counts_.data() + j * cells_u_;
      for (std::size_t i = first; i <= last; ++i) {
        covered_ += row[i] == 0;
        ++row[i];
      }
    }
  }

  [[nodiscard]] T covered_fraction() const { return T(covered_) / T(counts_.size()); }
  [[nodiscard]] std::size_t dents() const noexcept { return dents_; }
  [[nodiscard]] std::size_t cells_u() const noexcept { return cells_u_; }
  [[nodiscard]] std::size_t cells_v() const noexcept { return cells_v_; }
  [[nodiscard]] T cell_size() const noexcept { return cell_; }
  /// Dents covering each cell, row-major (v rows of u cells).
  [[nodiscard]] const std::vector<std::uint32_t>& counts() const noexcept { return counts_; }

  /// `u_m,v_m,dents` with one line per cell (cell centres), v-major: a gnuplot/ParaView map.
  void write_map_csv(std::ostream& out) const {
    out << "u_m,v_m,dents\n";
    for (std::size_t j = 0; j < cells_v_; ++j)
      for (std::size_t i = 0; i < cells_u_; ++i) {
        detail::write_number(out, u_min_ + (T(i) + T(0.5)) * cell_);
        out << ',';
        detail::write_number(out, v_min_ + (T(j) + T(0.5)) * cell_);
        out << ',' << counts_[j * cells_u_ + i] << '\n';
      }
  }

public:
  /// Checkpoint state (io/checkpoint.hpp).
  template <class Archive>
  void checkpoint(Archive& a) {
    a(covered_);
    a(dents_);
    a(counts_);
  }

private:
  T u_min_, v_min_, cell_;
  std::size_t cells_u_ = 0, cells_v_ = 0, covered_ = 0, dents_ = 0;
  std::vector<std::uint32_t> counts_;
};

/// An observer (on_target_impact) that dents a CoverageMap with each shot-target impact (Hertz
/// contact radius at its peak normal force, for the given shot-target pair) and records
/// (time, impacts, coverage) after each one.
template <class T = double>
class CoverageHistory {
public:
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  struct Row {
    T time;
    std::size_t impacts;
    T coverage;
  };

  CoverageHistory(CoverageMap<T> map, const PairProperties<T>& pair,
                  const Vector3& origin = Vector3::Zero(), const Vector3& u_axis = Vector3::UnitX(),
                  const Vector3& v_axis = Vector3::UnitY())
      : map_(std::move(map)), pair_(pair), origin_(origin), u_(u_axis), v_(v_axis) {
    require_positive("pair.effective_radius", pair.effective_radius);
    require_positive("pair.effective_youngs_modulus", pair.effective_youngs_modulus);
    require_in("u_axis.norm", u_.norm(), T(1) - T(1e-4), bound::closed, T(1) + T(1e-4), bound::closed);
    require_in("v_axis.norm", v_.norm(), T(1) - T(1e-4), bound::closed, T(1) + T(1e-4), bound::closed);
    require_in("u_axis.dot(v_axis)", u_.dot(v_), T(-1e-4), bound::closed, T(1e-4), bound::closed);
  }

  void on_target_impact(const TargetImpact<T>& impact) {
    const Vector3 d = impact.point - origin_;
    map_.add_dent(d.dot(u_), d.dot(v_), hertz_contact_radius(impact.peak_normal_force, pair_));
    rows_.push_back({impact.time, map_.dents(), map_.covered_fraction()});
  }

  [[nodiscard]] const CoverageMap<T>& map() const noexcept { return map_; }
  [[nodiscard]] const std::vector<Row>& rows() const noexcept { return rows_; }

  /// `time_s,impacts,coverage` and one line per impact.
  void write_csv(std::ostream& out) const {
    out << "time_s,impacts,coverage\n";
    for (const Row& r : rows_) {
      detail::write_number(out, r.time);
      out << ',' << r.impacts << ',';
      detail::write_number(out, r.coverage);
      out << '\n';
    }
  }

public:
  /// Checkpoint state (io/checkpoint.hpp).
  template <class Archive>
  void checkpoint(Archive& a) {
    a(map_);
    a(rows_);
  }

private:
  CoverageMap<T> map_;
  PairProperties<T> pair_;
  Vector3 origin_, u_, v_;
  std::vector<Row> rows_;
};

}  // namespace peendem
