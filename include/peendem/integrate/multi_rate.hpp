// peendem/integrate/multi_rate.hpp: multi-rate stepping for impact-driven flows. SI units (s,
// m, m/s, m/s^2).
//
// A shot in a peening stream is in contact for under 1 % of its flight. Multi-rate stepping
// advances the scene in macro steps of h = substeps * dt. At the start of each macro step every
// shot gets a bound on how far it can move within h:
//   free shot:    s = |v| h + |g| h^2 / 2 + margin        (exact free flight stays inside)
//   active shot:  s = v_cap h + |g| h^2 / 2 + margin,     v_cap = speed_margin * max |v|
// (an active shot may be struck and speed up, but in a dissipative scene no shot outruns the
// fastest one by more than the margin; the scene checks it at the end of the macro step and
// stops with a diagnostic if one did). A shot is active when it has an open contact, when its
// gap to the target is within s, or when its gap to another shot is within the sum of the two
// bounds, closed over chains (a shot that becomes active widens its bound and may pull in its
// neighbours). Active shots take the fine step dt exactly as in fixed stepping; all other shots
// advance in one exact ballistic step,
//   x += h v + h^2/2 g,   v += h g,
// which is what velocity Verlet gives for a constant force, so a shot's free flight is the same
// in both modes to rounding. Nothing can touch a free shot within h, so no contact is missed.
// Shots enter at macro-step boundaries (advanced ballistically by the emitter from their
// emission time) and leave the domain at macro-step boundaries.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <string>

#include "peendem/core/error.hpp"

namespace peendem {

/// Multi-rate stepping settings (scene/simulation.hpp reads them from SceneSettings).
template <class T = double>
struct MultiRate {
  /// Fine steps per macro step; 0 = off (every shot takes every step), else 2 .. 100000.
  int substeps = 0;
  /// v_cap = speed_margin * the fastest shot's speed at the macro step's start; >= 1.
  T speed_margin = T(1.25);
  /// Extra gap on every bound, as a fraction of the shot radius (rounding); >= 0.
  T gap_margin_fraction_of_radius = T(0.02);

  [[nodiscard]] bool enabled() const noexcept { return substeps > 0; }

  /// Throws peendem::invalid_argument naming the field that is out of range.
  void validate() const {
    if (substeps != 0)
      require_in("multi_rate.substeps", substeps, 2, bound::closed, 100000, bound::closed);
    require_in("multi_rate.speed_margin", speed_margin, T(1), bound::closed, T(100),
               bound::closed);
    require_in("multi_rate.gap_margin_fraction_of_radius", gap_margin_fraction_of_radius, T(0),
               bound::closed, T(10), bound::closed);
  }
};

/// Upper bound of the distance covered in time h from speed `speed` under an acceleration of
/// magnitude `gravity` (m), plus `margin`.
template <class T>
[[nodiscard]] T reach_bound(T speed, T gravity, T h, T margin) noexcept {
  return speed * h + T(0.5) * gravity * h * h + margin;
}

/// Exact free flight over h under constant acceleration g; returns the kinetic-energy change
/// per unit mass, g . (v + h g / 2) h (the work of gravity, for the scene's energy ledger).
template <class T>
T ballistic_advance(Eigen::Matrix<T, 3, 1>& position, Eigen::Matrix<T, 3, 1>& velocity,
                    const Eigen::Matrix<T, 3, 1>& gravity, T h) noexcept {
  const Eigen::Matrix<T, 3, 1> v_bar = velocity + (T(0.5) * h) * gravity;
  position += h * v_bar;
  velocity += h * gravity;
  return h * gravity.dot(v_bar);
}

}  // namespace peendem
