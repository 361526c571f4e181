// peendem/observe/stability_guard.hpp: run-time guards that stop a scene which has left the
// range where its results mean anything. SI units (s, m, m/s, J).
//
// Each guard is an observer with `on_step(const Sim&)` (scene/simulation.hpp calls it after
// every step) that throws peendem::simulation_error; the message names the check, the shot id,
// the step, the time and the quantity with its limit, e.g.
//   stability guard 'overlap': shot 17, step 4012, t = 2.5149e-04 s: overlap / radius = 0.71
//   exceeds the limit 0.5
// Simulation::run() flushes the observers that have `flush()` before the exception leaves it, so
// a streamed impact log (observe/impact_csv_stream.hpp) keeps every impact up to the failure.
//
// Guards are policies chosen at compile time: put the ones you want in the observer list, one
// by one or composed as StabilityGuard<G...> (DefaultStabilityGuard<T>: all four, in the order
// listed). A guard not in the list costs nothing; FiniteStateGuard is empty, the others hold
// their limits.
//   FiniteStateGuard    NaN or infinity in a shot's velocity, angular velocity or position, or
//                       in the energy ledger (a shot made non-finite between two steps is
//                       drifted to a NaN position and removed by the scene as outside the
//                       domain before observers see it: then the shot's id is not known)
//   OverlapGuard        overlap / radius of the deepest contact of the step > max_overlap_fraction
//                       (Hertz assumes delta << R; the paper's 100 m/s impact reaches 0.095)
//   TunnellingGuard     |v| dt > max_step_fraction * radius (a shot could cross a thin wall or
//                       the contact zone between two steps), or a centre behind the target face
//                       (inside the Box, behind a Plane, behind a Rectangle within its extent;
//                       a mesh target gets the step check only)
//   EnergyGrowthGuard   every `check_every_steps` steps: kinetic energy above what a dissipative
//                       scene can hold, emitted - removed + gravity work (EnergyLedger), by more
//                       than `relative_tolerance` of the energy emitted (contacts that make
//                       energy), or above the ledger's full balance by more than
//                       `unbooked_tolerance` of it (energy that entered unbooked: a state
//                       changed from outside). Assumes every contact is dissipative (CoR <= 1).
// Per step: FiniteStateGuard reads 9 doubles a shot, TunnellingGuard 7 and does one geometric
// test, OverlapGuard reads one value the force evaluation kept, EnergyGrowthGuard sums the
// kinetic energy once per check_every_steps steps. The loops are branch-free; only a failing
// check searches for the shot to name. Cost in the paper's scene: benchmarks/soak/RESULTS.md.
// When the scene lists the shots a step may have changed (Simulation::shots_to_check(): no
// gravity, a fixed step), FiniteStateGuard and TunnellingGuard check only those: every
// other shot kept the velocity with which it passed an earlier step and drifted, inside the
// domain, far from the target. That relies on the guard seeing every step, as the scene's
// observer does. A shot that fails a check is always listed; a listed shot gets the exact
// per-shot test directly (a check of all runs it only after its branch-free pre-test fails
// for some shot, which can differ from it at the last rounding).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>
#include <type_traits>
#include <variant>

#include "peendem/core/error.hpp"
#include "peendem/geometry/walls.hpp"

namespace peendem {

/// What a guard checks; StabilityGuard<G...>::checks(kind) says whether a composition has it.
enum class GuardKind { finite_state, tunnelling, overlap, energy_growth };

namespace detail {

inline constexpr std::string_view guard_name(GuardKind kind) noexcept {
  switch (kind) {
    case GuardKind::finite_state: return "finite_state";
    case GuardKind::tunnelling: return "tunnelling";
    case GuardKind::overlap: return "overlap";
    case GuardKind::energy_growth: return "energy_growth";
  }
  return "?";
}

/// "stability guard 'name': shot 17, step 4012, t = 2.5149e-04 s: " + what.
template <class Sim, class Id>
[[noreturn]] void throw_guard(GuardKind kind, const Sim& sim, const Id& shot_id,
                              const std::string& what) {
  std::ostringstream out;
  out.precision(9);
  out << "stability guard '" << guard_name(kind) << "': shot " << shot_id << ", step "
      << sim.steps() << ", t = " << sim.time() << " s: " << what;
  throw simulation_error(out.str());
}

template <class V>
std::string vector_text(const V& v) {
  std::ostringstream out;
  out.precision(9);
  out << '(' << v[0] << ", " << v[1] << ", " << v[2] << ')';
  return out.str();
}

/// 1 when any of the K arrays' values at index i is NaN or infinite, without a branch: x * 0
/// is (signed) zero only when x is finite, so the sum of the K products is zero only when all
/// K values are finite.
template <class T, std::size_t K>
unsigned not_finite_at(const T* const (&arrays)[K], std::size_t i) noexcept {
  T zero_if_finite = arrays[0][i] * T(0);
  for (std::size_t k = 1; k < K; ++k) zero_if_finite += arrays[k][i] * T(0);
  return unsigned(!(zero_if_finite == T(0)));
}

/// 1 when any of the n values of any of the K arrays is NaN or infinite, in one branch-free
/// pass (the sum runs per index, so it vectorises across indices without reassociating).
template <class T, std::size_t K>
unsigned any_not_finite(const T* const (&arrays)[K], std::size_t n) noexcept {
  unsigned bad = 0;
  for (std::size_t i = 0; i < n; ++i) bad |= not_finite_at(arrays, i);
  return bad;
}

}  // namespace detail

/// NaN or infinity in any shot's velocity, angular velocity or position.
template <class T = double>
struct FiniteStateGuard {
  static constexpr GuardKind kind = GuardKind::finite_state;

  /// Checks every shot, or only the ones the scene lists (`shots_to_check()`, if it has it):
  /// the others only drifted, quietly, since a step at which they passed.
  template <class Sim>
  void on_step(const Sim& sim) const {
    const auto& s = sim.particles();
    const T* const state[9] = {s.velocity.x(),         s.velocity.y(),
                               s.velocity.z(),         s.angular_velocity.x(),
                               s.angular_velocity.y(), s.angular_velocity.z(),
                               s.position.x(),         s.position.y(),
                               s.position.z()};
    if constexpr (requires { sim.shots_to_check(); })
      if (const auto* listed = sim.shots_to_check()) {
        for (const std::uint32_t i : *listed)
          if (detail::not_finite_at(state, i)) report(sim, i);
        check_ledger(sim);
        return;
      }
    const std::size_t n = s.size();
    if (!detail::any_not_finite(state, n)) {
      check_ledger(sim);
      return;
    }
    for (std::size_t i = 0; i < n; ++i) report(sim, i);
  }

private:
  /// Throws if shot i's state is not finite; velocity first: a bad velocity spoils the
  /// position in the same step's drift.
  template <class Sim>
  static void report(const Sim& sim, std::size_t i) {
    const auto& s = sim.particles();
    const auto check = [&](const char* name, const auto& v) {
      if (!v.allFinite())
        detail::throw_guard(kind, sim, s.id(i),
                            std::string(name) + " = " + detail::vector_text(v) +
                                " is not finite (limit: finite numbers)");
    };
    check("velocity", s.velocity[i]);
    check("angular_velocity", s.angular_velocity[i]);
    check("position", s.position[i]);
  }

  /// A state that turned non-finite between two steps (changed from outside) is drifted to a
  /// NaN position, which the scene removes as outside the domain before any observer sees the
  /// shot; its kinetic energy then spoils the ledger, which is what is left to report.
  template <class Sim>
  static void check_ledger(const Sim& sim) {
    const auto& l = sim.energy();
    // A finite sum has finite terms (only an overflow of finite ones makes it not finite):
    // one test for the usual case, the terms one by one otherwise.
    if (std::isfinite(double(l.emitted) + double(l.removed) + double(l.gravity_work) +
                      double(l.shot_target_work) + double(l.shot_shot_work)))
      return;
    const std::pair<const char*, double> sums[] = {{"emitted", double(l.emitted)},
                                                   {"removed", double(l.removed)},
                                                   {"gravity_work", double(l.gravity_work)},
                                                   {"shot_target_work", double(l.shot_target_work)},
                                                   {"shot_shot_work", double(l.shot_shot_work)}};
    for (const auto& [name, value] : sums)
      if (!std::isfinite(value))
        detail::throw_guard(kind, sim, "unknown (removed from the scene)",
                            std::string("energy ledger ") + name + " = " +
                                detail::format_value(value) +
                                " J is not finite (limit: finite numbers): a shot with a "
                                "non-finite state left the domain");
  }
};

/// A shot that moves more than max_step_fraction of its radius in one step, or whose centre is
/// behind the target face (optional: check_behind_target).
template <class T = double>
class TunnellingGuard {
public:
  static constexpr GuardKind kind = GuardKind::tunnelling;

  /// max_step_fraction in (0, 1]: beyond one radius a step can carry a shot past a contact.
  explicit TunnellingGuard(T max_step_fraction = T(0.5), bool check_behind_target = true)
      : max_step_fraction_(max_step_fraction), check_behind_target_(check_behind_target) {
    require_in("max_step_fraction", max_step_fraction, T(0), bound::open, T(1), bound::closed);
  }
  [[nodiscard]] T max_step_fraction() const noexcept { return max_step_fraction_; }
  [[nodiscard]] bool check_behind_target() const noexcept { return check_behind_target_; }

  /// Checks every shot, or only the ones the scene lists (`shots_to_check()`, if it has it):
  /// the others kept the velocity with which they passed, far from the target.
  template <class Sim>
  void on_step(const Sim& sim) const {
    const auto& s = sim.particles();
    const T dt = sim.settings().time_step;
    // |v| dt <= f r  <=>  |v|^2 <= (f / dt)^2 r^2, here with a relative 1e-9 (16 eps for float)
    // to spare for the roundings (a NaN fails it too); the exact test (check_step: a square
    // root, a division) decides only where this one fails.
    const T spare = std::max(T(1e-9), T(16) * std::numeric_limits<T>::epsilon());
    const T scale = max_step_fraction_ / dt, scale2 = scale * scale * (T(1) - spare);
    const T *vx = s.velocity.x(), *vy = s.velocity.y(), *vz = s.velocity.z(), *r = s.radius();
    const auto clearly_slow = [&](std::size_t i) {
      return vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i] <= scale2 * r[i] * r[i];
    };
    if constexpr (requires { sim.shots_to_check(); })
      if (const auto* listed = sim.shots_to_check()) {
        for (const std::uint32_t i : *listed)
          if (!clearly_slow(i)) check_step(sim, i);
        if (check_behind_target_)
          std::visit(
              [&](const auto& wall) {
                for (const std::uint32_t i : *listed) check_behind_one(sim, wall, i);
              },
              sim.settings().target);
        return;
      }
    const std::size_t n = s.size();
    unsigned fast = 0;
    for (std::size_t i = 0; i < n; ++i) fast |= unsigned(!clearly_slow(i));
    if (fast)
      for (std::size_t i = 0; i < n; ++i) check_step(sim, i);
    if (check_behind_target_)
      std::visit([&](const auto& wall) { check_behind(sim, wall); }, sim.settings().target);
  }

private:
  template <class Sim>
  void check_step(const Sim& sim, std::size_t i) const {
    const auto& s = sim.particles();
    const T dt = sim.settings().time_step;
    const T step_fraction = s.velocity[i].norm() * dt / s.radius(i);
    if (!(step_fraction <= max_step_fraction_)) {
      std::ostringstream what;
      what.precision(9);
      what << "|v| dt / radius = " << step_fraction << " exceeds the limit " << max_step_fraction_
           << " (|v| = " << s.velocity[i].norm() << " m/s, dt = " << dt << " s)";
      detail::throw_guard(kind, sim, s.id(i), what.str());
    }
  }

  template <class Sim>
  static void throw_behind(const Sim& sim, std::size_t i, T depth, const char* wall) {
    std::ostringstream what;
    what.precision(9);
    what << "centre behind the target face (" << wall << ") by " << depth
         << " m (limit: in front of the face)";
    detail::throw_guard(kind, sim, sim.particles().id(i), what.str());
  }

  /// Other targets (a triangle mesh: open or closed, one- or two-sided) have no inside test
  /// here; the step-length check still applies to them.
  template <class Sim, class Wall>
  static void check_behind(const Sim&, const Wall&) {}
  template <class Sim, class Wall>
  static void check_behind_one(const Sim&, const Wall&, std::size_t) {}

  template <class Sim>
  static void check_behind(const Sim& sim, const Plane<T>& plane) {
    const auto& s = sim.particles();
    const T *x = s.position.x(), *y = s.position.y(), *z = s.position.z();
    const auto& n = plane.normal();
    const T offset = n.dot(plane.point());
    unsigned behind = 0;
    for (std::size_t i = 0; i < s.size(); ++i)
      behind |= unsigned(n.x() * x[i] + n.y() * y[i] + n.z() * z[i] < offset);
    if (behind)
      for (std::size_t i = 0; i < s.size(); ++i) check_behind_one(sim, plane, i);
  }
  template <class Sim>
  static void check_behind_one(const Sim& sim, const Plane<T>& plane, std::size_t i) {
    if (const T d = plane.signed_distance(sim.particles().position[i]); d < T(0))
      throw_behind(sim, i, -d, "plane");
  }

  template <class Sim>
  static void check_behind(const Sim& sim, const Rectangle<T>& rect) {
    for (std::size_t i = 0; i < sim.particles().size(); ++i) check_behind_one(sim, rect, i);
  }
  template <class Sim>
  static void check_behind_one(const Sim& sim, const Rectangle<T>& rect, std::size_t i) {
    const auto rel = (sim.particles().position[i] - rect.centre()).eval();
    const T a = rel.dot(rect.u_axis()), b = rel.dot(rect.v_axis()), d = rel.dot(rect.normal());
    // Beyond its edges a rectangle is open on both sides; within them, behind is solid.
    if (d < T(0) && std::abs(a) <= rect.half_width_u() && std::abs(b) <= rect.half_width_v())
      throw_behind(sim, i, -d, "rectangle");
  }

  template <class Sim>
  static void check_behind(const Sim& sim, const Box<T>& box) {
    const auto& s = sim.particles();
    const auto &lo = box.min_corner(), &hi = box.max_corner();
    const T *x = s.position.x(), *y = s.position.y(), *z = s.position.z();
    unsigned inside = 0;
    for (std::size_t i = 0; i < s.size(); ++i)
      inside |= unsigned((x[i] > lo.x()) & (x[i] < hi.x()) & (y[i] > lo.y()) & (y[i] < hi.y()) &
                         (z[i] > lo.z()) & (z[i] < hi.z()));
    if (inside)
      for (std::size_t i = 0; i < s.size(); ++i) check_behind_one(sim, box, i);
  }
  template <class Sim>
  static void check_behind_one(const Sim& sim, const Box<T>& box, std::size_t i) {
    const auto p = sim.particles().position[i];
    if ((p.array() > box.min_corner().array()).all() && (p.array() < box.max_corner().array()).all())
      throw_inside(sim, box, i);
  }
  /// (Apart, so that the test above stays small enough to be inlined in the guard's loop.)
  template <class Sim>
  [[gnu::cold, gnu::noinline]] static void throw_inside(const Sim& sim, const Box<T>& box,
                                                       std::size_t i) {
    throw_behind(sim, i, box.contact(sim.particles().position[i], T(0)).overlap, "box");  // depth
  }

  T max_step_fraction_;
  bool check_behind_target_;
};

/// The deepest contact of the step's force evaluation deeper than max_overlap_fraction of the
/// radius (of the smaller shot in a shot-shot contact).
template <class T = double>
class OverlapGuard {
public:
  static constexpr GuardKind kind = GuardKind::overlap;

  /// max_overlap_fraction in (0, 1].
  explicit OverlapGuard(T max_overlap_fraction = T(0.5))
      : max_overlap_fraction_(max_overlap_fraction) {
    require_in("max_overlap_fraction", max_overlap_fraction, T(0), bound::open, T(1),
               bound::closed);
  }
  [[nodiscard]] T max_overlap_fraction() const noexcept { return max_overlap_fraction_; }

  template <class Sim>
  void on_step(const Sim& sim) const {
    const auto& deepest = sim.deepest_contact();
    if (deepest.overlap_fraction <= max_overlap_fraction_) return;  // NaN fails too
    std::ostringstream what;
    what.precision(9);
    what << "overlap / radius = " << deepest.overlap_fraction << " exceeds the limit "
         << max_overlap_fraction_;
    detail::throw_guard(kind, sim, deepest.shot_id, what.str());
  }

private:
  T max_overlap_fraction_;
};

/// Kinetic energy the scene cannot have, checked once per check_every_steps steps (at the first
/// step seen at or past each multiple):
///  - contacts that made energy: KE > emitted - removed + gravity work + relative_tolerance *
///    emitted. With dissipative contacts, KE - (emitted - removed + gravity work) is the contact
///    work, <= 0 but for the explicit scheme's error on nearly elastic contacts (3e-7 of the
///    impact energy at 400 steps per contact, elastic); summed over the run it scales with the
///    energy emitted, hence the tolerance relative to it.
///  - energy that entered unbooked (a state changed from outside the step): KE above the
///    ledger's full balance, expected_kinetic_energy(), by more than unbooked_tolerance *
///    emitted (the ledger closes to rounding: 1e-9 of emitted is far above it, see
///    tests/scene/test_simulation.cpp and benchmarks/soak/RESULTS.md).
/// The diagnostic names the shot with the most kinetic energy, fine-stepped or (multi-rate
/// stepping) flying ballistically.
template <class T = double>
class EnergyGrowthGuard {
public:
  static constexpr GuardKind kind = GuardKind::energy_growth;

  /// relative_tolerance in (0, 1e3]; check_every_steps >= 1; unbooked_tolerance in (0, 1].
  explicit EnergyGrowthGuard(T relative_tolerance = T(1e-2), std::uint64_t check_every_steps = 64,
                             T unbooked_tolerance = T(1e-9))
      : relative_tolerance_(relative_tolerance),
        unbooked_tolerance_(unbooked_tolerance),
        check_every_steps_(check_every_steps) {
    require_in("relative_tolerance", relative_tolerance, T(0), bound::open, T(1e3), bound::closed);
    require_in("check_every_steps", check_every_steps, std::uint64_t(1), bound::closed,
               std::numeric_limits<std::uint64_t>::max(), bound::closed);
    require_in("unbooked_tolerance", unbooked_tolerance, T(0), bound::open, T(1), bound::closed);
  }
  [[nodiscard]] T relative_tolerance() const noexcept { return relative_tolerance_; }
  [[nodiscard]] T unbooked_tolerance() const noexcept { return unbooked_tolerance_; }
  [[nodiscard]] std::uint64_t check_every_steps() const noexcept { return check_every_steps_; }

  /// Checks at the first step seen at or past each multiple of check_every_steps: a ballistic
  /// jump of multi-rate stepping may pass over the multiple itself.
  template <class Sim>
  void on_step(const Sim& sim) const {
    const std::uint64_t block = sim.steps() / check_every_steps_;
    if (block == checked_block_) return;
    checked_block_ = block;
    const auto& ledger = sim.energy();
    const T kinetic = sim.kinetic_energy();
    const T budget = ledger.emitted - ledger.removed + ledger.gravity_work;
    const T limit = budget + relative_tolerance_ * ledger.emitted;
    const T booked = ledger.expected_kinetic_energy();
    const T booked_limit = booked + unbooked_tolerance_ * ledger.emitted;
    if (kinetic <= limit && kinetic <= booked_limit) return;  // NaN fails too
    std::ostringstream what;
    what.precision(9);
    what << "kinetic energy = " << kinetic << " J exceeds the limit ";
    // The ledger not closing is the sharper diagnosis: energy came from outside the step.
    if (!(kinetic <= booked_limit))
      what << booked_limit << " J = the ledger's balance (" << booked << " J) + "
           << unbooked_tolerance_ << " * emitted (" << ledger.emitted
           << " J): energy entered unbooked";
    else
      what << limit << " J = emitted - removed + gravity work (" << budget << " J) + "
           << relative_tolerance_ << " * emitted (" << ledger.emitted << " J): contacts made energy";
    // The shot with the most kinetic energy, the likeliest culprit: among the fine-stepped
    // shots and, with multi-rate stepping, the ones flying ballistically too.
    const auto& s = sim.particles();
    const auto* top_store = &s;
    std::size_t top = 0;
    T top_energy = -std::numeric_limits<T>::infinity();
    const auto search = [&](const auto& store) {
      for (std::size_t i = 0; i < store.size(); ++i) {
        const T e = store.kinetic_energy(i);
        if (!(e <= top_energy)) top_store = &store, top = i, top_energy = e;
      }
    };
    search(s);
    if constexpr (requires { sim.ballistic_particles(); }) search(sim.ballistic_particles());
    if (top_energy == -std::numeric_limits<T>::infinity())
      detail::throw_guard(kind, sim, "none (no shot in the scene)", what.str());
    what << "; this shot has " << top_energy << " J, the most";
    detail::throw_guard(kind, sim, top_store->id(top), what.str());
  }

private:
  T relative_tolerance_;
  T unbooked_tolerance_;
  std::uint64_t check_every_steps_;
  mutable std::uint64_t checked_block_ = 0;  ///< steps / check_every_steps at the last check
};

/// Several guards as one observer, run in the order given. Put FiniteStateGuard first (a NaN
/// spoils every other quantity) and OverlapGuard before TunnellingGuard: a runaway overlap is
/// seen by the force evaluation, before the kick that turns it into a runaway speed.
template <class... Guards>
class StabilityGuard {
public:
  StabilityGuard() = default;
  explicit StabilityGuard(Guards... guards)
    requires(sizeof...(Guards) > 0)
      : guards_(std::move(guards)...) {}

  /// Whether this composition runs the check `kind`.
  static constexpr bool checks(GuardKind kind) noexcept { return ((Guards::kind == kind) || ...); }

  template <class Sim>
  void on_step(const Sim& sim) const {
    std::apply([&](const auto&... g) { (g.on_step(sim), ...); }, guards_);
  }

  template <class G>
  [[nodiscard]] const G& get() const noexcept {
    return std::get<G>(guards_);
  }
  template <class G>
  [[nodiscard]] G& get() noexcept {
    return std::get<G>(guards_);
  }

private:
  [[no_unique_address]] std::tuple<Guards...> guards_;
};

/// All four checks with their default limits.
template <class T = double>
using DefaultStabilityGuard =
    StabilityGuard<FiniteStateGuard<T>, OverlapGuard<T>, TunnellingGuard<T>, EnergyGrowthGuard<T>>;

}  // namespace peendem
