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
//
// Ballistic jumps (on by default): within a macro step, while no contact is open, the active
// shots feel gravity alone, so they too fly exactly ballistically until the first touch among
// them (the free shots cannot reach them within h). The scene takes the earliest time any of
// them could touch the target (a lower bound: for a plane or a box the distance along the path
// is convex, so it stays above its tangent; other targets are bounded by |v|) or another active
// shot (exact: their relative motion is linear), and flies them ballistically up to two fine
// steps before it; the fine steps resume there, so a contact starts at the fine step it would
// start at with every step taken, and a resolved contact is found one step ahead as usual. A
// shot emitted during a jump enters at its end where its free flight from the emission puts it
// (the jump tests its path too, from the jump's start); with every step taken it would enter at
// the end of the step of its emission, on the same path.
// Free shots enter at macro-step boundaries (advanced ballistically by the emitter from their
// emission time) and leave the domain at macro-step boundaries.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <string>

#include "peendem/core/error.hpp"
#include "peendem/core/lanes.hpp"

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
  /// Ballistic jumps of the active shots while no contact is open (see the header).
  bool ballistic_jumps = true;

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

/// Lower bound of the time until a gap closes, from gap(t) >= gap - approach_speed t -
/// gravity t^2 / 2 (s): 0 when the gap is not positive (or NaN), infinity when it never closes.
/// An approaching gap has `margin` taken off first (rounding); a receding one stays above its
/// present value until gravity could turn it, far ahead, so it needs none.
template <class T>
[[nodiscard]] T time_to_close(T gap, T approach_speed, T gravity, T margin) noexcept {
  const T c = approach_speed > T(0) ? gap - margin : gap;
  if (!(c > T(0))) return T(0);
  const T root = std::sqrt(approach_speed * approach_speed + T(2) * gravity * c);
  // The positive root of gravity t^2 / 2 + approach_speed t - c, in the form that does not
  // cancel.
  if (approach_speed > T(0)) return T(2) * c / (approach_speed + root);
  return gravity > T(0) ? (root - approach_speed) / gravity : std::numeric_limits<T>::infinity();
}

/// When two bodies on the linear relative path dx + dv t, apart now (|dx| > reach), first come
/// within reach + margin (s): 0 if they touch now (or the input is NaN), infinity if they draw
/// apart or pass by.
template <class T>
[[nodiscard]] T touch_time(const Eigen::Matrix<T, 3, 1>& dx, const Eigen::Matrix<T, 3, 1>& dv,
                           T reach, T margin) noexcept {
  const T d2 = dx.squaredNorm();
  if (!(d2 > reach * reach)) return T(0);
  const T b = dx.dot(dv);
  if (b >= T(0)) return std::numeric_limits<T>::infinity();  // the distance only grows
  const T c = d2 - (reach + margin) * (reach + margin);
  if (!(c > T(0))) return T(0);
  const T discriminant = b * b - dv.squaredNorm() * c;
  if (discriminant < T(0)) return std::numeric_limits<T>::infinity();  // passing by
  return c / (-b + std::sqrt(discriminant));
}

/// When two bodies on the linear relative path d + t w (t >= 0) first come within `reach` of
/// each other (s): 0 if they are within it now (or the input is NaN), infinity if they never
/// are. One formula for T (S = T) and for xsimd batches of T.
template <class T, class S = T>
[[nodiscard]] S first_within(S dx, S dy, S dz, S wx, S wy, S wz, S reach) noexcept {
  using std::sqrt;
  const S c = dx * dx + dy * dy + dz * dz - reach * reach;
  const S b = dx * wx + dy * wy + dz * wz;  // < 0: closing
  const S discriminant = b * b - (wx * wx + wy * wy + wz * wz) * c;
  // The lesser root of |w|^2 t^2 + 2 b t + c, in the form that does not cancel.
  const S root = c / (sqrt(select(discriminant > S(T(0)), discriminant, S(T(0)))) - b);
  const S never = S(std::numeric_limits<T>::infinity());
  return select(c > S(T(0)),
                select((b < S(T(0))) & (discriminant >= S(T(0))), root, never), S(T(0)));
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
