// peendem/integrate/binary_impact.hpp: one impact of a sphere on a wall or on another sphere,
// integrated with velocity Verlet, either at a fixed global step or as a resolved contact.
// SI units.
//
// Scheme (both modes): kick-drift-kick velocity Verlet for translation and rotation (spheres:
// orientation is not needed). It is symplectic and time-reversible for the elastic part; the
// velocity-dependent damping and the tangential spring are evaluated with the half-step
// velocities, the only velocities the scheme has before the second kick, which keeps it
// explicit (the scheme is then first order in the damping: what ExactRestitution's map absorbs).
//
// Resolved contact (peendem's default): the contact starts exactly at the touch (found
// ballistically) and takes steps of t_el / N, where t_el is the elastic Hertz duration at the
// impact's normal speed and N = steps_per_contact. Its dimensionless trajectory is then the same
// for every impact, so ExactRestitution's map, built for N, makes the delivered normal CoR the
// prescribed one at any N (restitution_map.hpp). Fixed step: the contact is sampled by the
// global step, with the touch at a given phase of a step, as EDEM and LIGGGHTS do.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>

#include "peendem/contact/contact_law.hpp"
#include "peendem/core/effective.hpp"
#include "peendem/core/error.hpp"
#include "peendem/core/time_step.hpp"

namespace peendem {

template <class T = double>
struct Body {
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  Vector3 position = Vector3::Zero();
  Vector3 velocity = Vector3::Zero();
  Vector3 angular_velocity = Vector3::Zero();
  T radius = T(0);
  T mass = T(0);
  T inverse_inertia = T(0);

  static Body solid_sphere(T radius, T density) {
    Body b;
    b.radius = radius;
    b.mass = sphere_mass(radius, density);
    b.inverse_inertia = T(1) / sphere_moment_of_inertia(radius, b.mass);
    return b;
  }
  T kinetic_energy() const {
    return T(0.5) * mass * velocity.squaredNorm() +
           T(0.5) * angular_velocity.squaredNorm() / inverse_inertia;
  }
};

/// Fixed global step dt; the touch falls at `touch_phase` (0..1) of a step.
struct FixedStep {
  double dt;
  double touch_phase = 0.5;
};
/// Resolved contact with N steps per elastic contact duration at the impact speed.
struct ResolvedContact {
  int steps_per_contact = 64;

  /// Never coarser than the global step dt would sample a contact of elastic duration t_el.
  static ResolvedContact for_step(double dt, double elastic_duration, int min_steps = 64) {
    require_positive("dt", dt);
    return {std::max(min_steps, static_cast<int>(std::ceil(elastic_duration / dt)))};
  }
};

/// Below this many steps per contact explicit Verlet with Hertz damping is not reliably stable
/// (the linearised Hertz frequency at peak overlap alone needs > 2.0; damping and the overlap
/// growth it allows need margin): peendem refuses such a step.
inline constexpr double minimum_stable_steps_per_contact = 4.0;

template <class T = double>
struct ImpactSetup {
  Body<T> shot;                   ///< body i
  std::optional<Body<T>> other;   ///< body j; absent: a flat wall of infinite mass
  PairProperties<T> pair;         ///< E*, G*, R*, m* of the pair
  double normal_restitution = 1;
  double tangential_restitution = 1;
  double friction = 0;
  Eigen::Matrix<T, 3, 1> wall_normal = Eigen::Matrix<T, 3, 1>::UnitZ();  ///< unit
  Eigen::Matrix<T, 3, 1> wall_point = Eigen::Matrix<T, 3, 1>::Zero();    ///< a point of the wall
  /// Uniform acceleration (m/s^2) on the bodies during the contact; it breaks the exact scaling
  /// of the resolved contact by g t_c / v (~1e-7 for shot peening), nothing more.
  Eigen::Matrix<T, 3, 1> gravity = Eigen::Matrix<T, 3, 1>::Zero();
};

template <class T = double>
struct ImpactResult {
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  double cor_normal = 0;        ///< rebound / incoming normal speed (relative)
  double cor_tangential = 0;    ///< rebound / incoming tangential speed of the centre (signed; NaN at normal incidence)
  double peak_normal_force = 0;  ///< N
  double max_overlap = 0;        ///< m
  double contact_duration = 0;   ///< s
  double contact_dt = 0;         ///< step used inside the contact (s)
  long steps_in_contact = 0;
  double kinetic_energy_in = 0, kinetic_energy_out = 0;  ///< J (both bodies)
  Vector3 rebound_velocity = Vector3::Zero();
  Vector3 rebound_angular_velocity = Vector3::Zero();
  Body<T> shot_after;            ///< the shot at `elapsed` after the touch (contact over)
  std::optional<Body<T>> other_after;
  double elapsed = 0;            ///< time from the touch to the state above (whole steps), s
};

/// A wall impact's normal figures in continuous time (continuous_wall_impact).
struct NormalImpactShape {
  double peak_normal_force = 0;  ///< N
  double contact_duration = 0;   ///< s
};

/// The peak normal force and the duration of a sphere's impact on a flat wall at normal speed
/// `normal_speed` (m/s), in continuous time: the normal motion on a wall is the universal
/// dimensionless impact of restitution_map.hpp (the tangential force lies in the wall's plane
/// and does not enter it), taken from the continuous-time map at the damping the law gives
/// `normal_restitution` in continuous time and scaled by the impact's time t0 and force
/// F_e(v t0). A resolved contact's own steps deliver the CoR exactly but these two only to
/// their step (+1.2 % and -0.6 % at 64 steps for CoR 0.4). nullopt for a normal law without
/// `impact_smoothing_power` or damping beyond the map. Gravity's share of the normal force
/// (~1e-7 of it in a peening impact) is left out.
template <class Law, class T>
std::optional<NormalImpactShape> continuous_wall_impact(const Law& law, const PairProperties<T>& pair,
                                                        double normal_restitution, T normal_speed) {
  using Normal = typename Law::normal_law;
  if constexpr (!requires { Normal::impact_smoothing_power; }) {
    return std::nullopt;
  } else {
    require_positive("normal_speed", double(normal_speed));
    const double alpha = law.damping.template alpha<Normal>(normal_restitution, 0);
    const auto& map = RestitutionMap::cached<Normal>(law.damping.no_tension, 0);
    const double peak = map.peak_force_at(alpha), duration = map.duration_at(alpha);
    if (!std::isfinite(peak) || !std::isfinite(duration)) return std::nullopt;
    const double k = double(law.normal.stiffness(pair)), v = double(normal_speed);
    const double t0 = Normal::impact_time_scale(k, double(pair.effective_mass), v);
    return NormalImpactShape{Normal::elastic_force(k, v * t0) * peak, t0 * duration};
  }
}

/// No sampling of the state during a contact.
struct NoSamples {
  template <class B>
  void operator()(const B&, const std::optional<B>&) const noexcept {}
};

namespace detail {

struct NoSecondBody {};

/// One impact in progress: its constants (law, coefficients, wall, gravity) and the state a
/// step advances. `two`: body b is a sphere; otherwise a flat wall of infinite mass, known at
/// compile time so that the wall's steps carry no second body. A sample between two steps is
/// a step of a copy of the state alone.
template <class T, class Law, bool two>
class ImpactPair {
public:
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  using SecondBody = std::conditional_t<two, Body<T>, NoSecondBody>;
  using SecondTorque = std::conditional_t<two, Vector3, NoSecondBody>;
  static constexpr bool two_bodies = two;

  struct Sample {
    double overlap, normal_force, approach;
  };
  struct State {
    Body<T> a;
    [[no_unique_address]] SecondBody b;
    typename Law::template History<T> history{};
    Vector3 fa, ta;
    [[no_unique_address]] SecondTorque tb;
    Sample last{};
  };

  ImpactPair(const Law& law, const ImpactSetup<T>& s, int steps_for_map)
      : law_(law), wall_normal_(s.wall_normal), wall_point_(s.wall_point), gravity_(s.gravity) {
    coeff_ = law.coefficients(s.pair, s.normal_restitution, s.tangential_restitution,
                              s.friction, steps_for_map);
    state_.a = s.shot;
    inverse_mass_a_ = T(1) / s.shot.mass;
    has_gravity_ = (gravity_.array() != T(0)).any();  // a NaN counts (and stops the contact)
    if constexpr (two) state_.b = *s.other, inverse_mass_b_ = T(1) / s.other->mass;
    reset_contact(state_);
  }
  State& state() { return state_; }

  /// Geometry of the pair in state s: overlap, normal (from b to a), arms.
  void geometry(const State& s, T& overlap, Vector3& n, T& arm_a, T& arm_b) const {
    if constexpr (!two) {
      n = wall_normal_;
      overlap = s.a.radius - (s.a.position - wall_point_).dot(n);
      arm_a = s.a.radius - overlap / 2;  // the contact plane halves the overlap, as between spheres
      arm_b = 0;
    } else {
      const Vector3 d = s.a.position - s.b.position;
      const T dist = d.norm();
      n = dist > T(0) ? Vector3(d / dist) : Vector3::UnitZ();
      overlap = s.a.radius + s.b.radius - dist;
      arm_a = s.a.radius - overlap / 2;
      arm_b = s.b.radius - overlap / 2;
    }
  }

  static Vector3 relative_velocity(const State& s) {
    if constexpr (two) return Vector3(s.a.velocity - s.b.velocity);
    else return s.a.velocity;
  }

  /// One kick-drift-kick step of size h of state s; returns the contact's state after it.
  /// Flattened: in a large translation unit (a whole scene) the compiler would otherwise keep
  /// the contact law a call away, at ~40 % more instructions per step (callgrind).
  [[gnu::flatten]] Sample advance(State& s, T h) const {
    kick(s, h / 2);
    s.a.position += h * s.a.velocity;
    if constexpr (two) s.b.position += h * s.b.velocity;
    force(s, h);
    kick(s, h / 2);
    return s.last;
  }
  Sample step(T h) { return advance(state_, h); }
  void drift(T t) {
    state_.a.position += t * state_.a.velocity;
    if constexpr (two) state_.b.position += t * state_.b.velocity;
  }

private:
  static void reset_contact(State& s) {
    s.history = {};
    s.fa.setZero(), s.ta.setZero();
    if constexpr (two) s.tb.setZero();
  }
  void kick(State& s, T h) const {
    if (has_gravity_) s.a.velocity += h * gravity_;
    s.a.velocity += (h * inverse_mass_a_) * s.fa;
    s.a.angular_velocity += h * s.a.inverse_inertia * s.ta;
    if constexpr (two) {
      if (has_gravity_) s.b.velocity += h * gravity_;
      s.b.velocity -= (h * inverse_mass_b_) * s.fa;
      s.b.angular_velocity += h * s.b.inverse_inertia * s.tb;
    }
  }
  void force(State& s, T h) const {
    T overlap, arm_a, arm_b;
    Vector3 n;
    geometry(s, overlap, n, arm_a, arm_b);
    Vector3 vrel = relative_velocity(s) - cross3(arm_a * s.a.angular_velocity, n);
    if constexpr (two) vrel -= cross3(arm_b * s.b.angular_velocity, n);
    const T approach = -vrel.dot(n);
    if (overlap <= T(0)) {
      reset_contact(s);
      s.last = {double(overlap), 0.0, double(approach)};
      return;
    }
    ContactKinematics<T> kin{overlap, {n.x(), n.y(), n.z()}, {vrel.x(), vrel.y(), vrel.z()}};
    const auto f = law_.evaluate(coeff_, kin, s.history, h);
    s.fa = Vector3(f.total.x, f.total.y, f.total.z);
    const Vector3 ft(f.tangential.x, f.tangential.y, f.tangential.z);
    const Vector3 nxft = cross3(n, ft);
    s.ta = -arm_a * nxft;
    if constexpr (two) s.tb = -arm_b * nxft;
    s.last = {double(overlap), double(f.normal_force), double(approach)};
  }

  /// a x b in scalar operations (Eigen's packet form of the 3-vector cross product is longer
  /// in latency, and the step is one latency chain).
  static Vector3 cross3(const Vector3& a, const Vector3& b) {
    return Vector3(a.y() * b.z() - a.z() * b.y(), a.z() * b.x() - a.x() * b.z(),
                   a.x() * b.y() - a.y() * b.x());
  }

  const Law& law_;
  ContactCoefficients<T> coeff_{};
  Vector3 wall_normal_, wall_point_, gravity_;
  T inverse_mass_a_ = 0, inverse_mass_b_ = 0;
  bool has_gravity_ = false;
  State state_;
};

/// Vertex of the parabola through three equally spaced samples (refines a sampled maximum).
inline double parabolic_peak(double ym, double y0, double yp) {
  const double curvature = ym - 2 * y0 + yp;
  if (!(curvature < 0)) return y0;
  const double shift = 0.5 * (ym - yp) / curvature;
  return y0 - 0.25 * (ym - yp) * shift;
}

/// What the steps of a contact found: the step that ended it (1-based), the sampled maxima
/// (refined by parabolas), and the time of the end from the touch.
struct ContactSteps {
  long steps = 0;
  double peak_normal_force = 0, max_overlap = 0, end_time = 0;
};

[[noreturn, gnu::cold, gnu::noinline]] inline void throw_non_finite_contact(long step) {
  throw simulation_error("impact: non-finite overlap or force at contact step " +
                         std::to_string(step));
}
[[noreturn, gnu::cold, gnu::noinline]] inline void throw_endless_contact() {
  throw simulation_error("impact: contact did not end within the step budget");
}

// A sanitizer build does not flatten the contact's loop: with the instrumentation, inlining
// the step there twice (step and sample) triples such a build's compile time (525 s against
// 192 s for tests/scene/test_simulation.cpp), and it is not a build for speed.
#if defined(__SANITIZE_ADDRESS__)
#define PEENDEM_FLATTEN_CONTACT_LOOP
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define PEENDEM_FLATTEN_CONTACT_LOOP
#endif
#endif
#ifndef PEENDEM_FLATTEN_CONTACT_LOOP
#define PEENDEM_FLATTEN_CONTACT_LOOP [[gnu::flatten]]
#endif

/// The steps of integrate_impact from the touch (at `lead` into the first step) to the end of
/// the contact, with the samples that fall between. Flattened, so that the step is inlined into
/// the loop with its contact law (BM_resolved_wall_impact: 4.7 to 4.2 us an impact, against a
/// call per step).
template <class Pair, class T, class OnSample>
PEENDEM_FLATTEN_CONTACT_LOOP ContactSteps step_through_contact(Pair& pair, T h, T lead,
                                                               long max_steps, bool no_tension,
                                                               double first_sample,
                                                               double sample_interval,
                                                               OnSample& on_sample) {
  double prev_force = 0, prev2_force = 0, peak_force = 0, peak_force_refined = 0;
  double prev_overlap = 0, prev2_overlap = 0, peak_overlap = 0, peak_overlap_refined = 0;
  long k = 0;
  bool in_contact = false;
  double next_sample = first_sample;
  ContactSteps out;
  for (; k < max_steps; ++k) {
    // Samples that fall inside this step: a copy advanced by the fraction of the step.
    while (next_sample < (k + 1) * double(h) - double(lead)) {
      auto copy = pair.state();
      const double into_step = next_sample - (k * double(h) - double(lead));
      if (into_step > 0) pair.advance(copy, T(into_step));
      if constexpr (Pair::two_bodies) on_sample(copy.a, std::optional<Body<T>>(copy.b));
      else on_sample(copy.a, std::optional<Body<T>>{});
      next_sample += sample_interval;
    }
    const auto s = pair.step(h);
    if (!std::isfinite(s.overlap) || !std::isfinite(s.normal_force)) throw_non_finite_contact(k);
    if (s.overlap > 0) in_contact = true;
    // Refine the sampled maxima when the sample before was the largest so far.
    if (k >= 1 && prev_force >= peak_force && prev_force >= s.normal_force) {
      peak_force = prev_force;
      peak_force_refined = parabolic_peak(prev2_force, prev_force, s.normal_force);
    }
    if (k >= 1 && prev_overlap >= peak_overlap && prev_overlap >= s.overlap) {
      peak_overlap = prev_overlap;
      peak_overlap_refined = parabolic_peak(prev2_overlap, prev_overlap, s.overlap);
    }
    const bool ended = in_contact && s.approach < 0 &&
                       (s.overlap <= 0 || (no_tension && s.normal_force <= 0));
    if (ended) {
      // End of contact inside this step, by linear interpolation of what crossed zero.
      const double now = (k + 1) * double(h) - double(lead);
      const bool by_overlap = s.overlap <= 0;
      const double before = by_overlap ? prev_overlap : prev_force;
      const double after = by_overlap ? s.overlap : s.normal_force;
      const double frac = before > after ? before / (before - after) : 1.0;
      out.end_time = now - double(h) * (1 - std::clamp(frac, 0.0, 1.0));
      out.steps = k + 1;
      break;
    }
    prev2_force = prev_force, prev_force = s.normal_force;
    prev2_overlap = prev_overlap, prev_overlap = s.overlap;
  }
  if (k == max_steps) throw_endless_contact();
  out.peak_normal_force = std::max(peak_force, peak_force_refined);
  out.max_overlap = std::max(peak_overlap, peak_overlap_refined);
  return out;
}

template <bool two, class T, class Law, class Stepping, class OnSample>
ImpactResult<T> integrate_impact(const Law& law, const ImpactSetup<T>& setup, Stepping stepping,
                                 double first_sample, double sample_interval,
                                 OnSample& on_sample);

}  // namespace detail

/// Integrates one impact. The setup's bodies are placed at the touch: the shot's surface (or the
/// two spheres' surfaces) just touching, velocities pointing into the contact.
/// `on_sample(shot, other)` is called with the bodies' state at times first_sample,
/// first_sample + sample_interval, ... after the touch, for as long as the contact lasts
/// (a host solver uses it to know the bodies at its own step boundaries); the samples are taken
/// on copies and do not disturb the contact's own steps.
template <class T, class Law, class Stepping, class OnSample = NoSamples>
ImpactResult<T> simulate_impact(const Law& law, const ImpactSetup<T>& setup, Stepping stepping,
                                double first_sample, double sample_interval, OnSample&& on_sample);

template <class T, class Law, class Stepping>
ImpactResult<T> simulate_impact(const Law& law, const ImpactSetup<T>& setup, Stepping stepping) {
  return simulate_impact(law, setup, stepping, std::numeric_limits<double>::infinity(), 1.0,
                         NoSamples{});
}

template <class T, class Law, class Stepping, class OnSample>
ImpactResult<T> simulate_impact(const Law& law, const ImpactSetup<T>& setup, Stepping stepping,
                                double first_sample, double sample_interval, OnSample&& on_sample) {
  if (setup.other)
    return detail::integrate_impact<true>(law, setup, stepping, first_sample, sample_interval,
                                          on_sample);
  return detail::integrate_impact<false>(law, setup, stepping, first_sample, sample_interval,
                                         on_sample);
}

namespace detail {

template <bool two, class T, class Law, class Stepping, class OnSample>
ImpactResult<T> integrate_impact(const Law& law, const ImpactSetup<T>& setup, Stepping stepping,
                                 double first_sample, double sample_interval,
                                 OnSample& on_sample) {
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  constexpr bool resolved = std::is_same_v<Stepping, ResolvedContact>;

  // Incoming relative state at the touch.
  const Vector3 n0 = setup.other ? Vector3((setup.shot.position - setup.other->position).normalized())
                                 : setup.wall_normal;
  const Vector3 v_in = setup.other ? Vector3(setup.shot.velocity - setup.other->velocity)
                                   : setup.shot.velocity;
  const T vn_in = -v_in.dot(n0);
  require_positive("normal_speed", double(vn_in));
  const Vector3 vt_in = v_in + vn_in * n0;
  const T elastic_duration = T(Law::normal_law::elastic_duration_in_time_scales) *
                             Law::normal_law::impact_time_scale(law.normal.stiffness(setup.pair),
                                                                setup.pair.effective_mass, vn_in);
  T h;
  int steps_for_map = 0;
  if constexpr (resolved) {
    require_in("steps_per_contact", stepping.steps_per_contact, 8, bound::closed, 100000,
               bound::closed);
    h = elastic_duration / T(stepping.steps_per_contact);
    steps_for_map = stepping.steps_per_contact;
  } else {
    h = T(stepping.dt);
    const double limit = double(elastic_duration) / minimum_stable_steps_per_contact;
    if (!(stepping.dt > 0) || stepping.dt > limit)
      detail::throw_out_of_range(
          "dt", detail::format_value(stepping.dt),
          "(0, " + detail::format_value(limit) + "] s: at least " +
              detail::format_value(minimum_stable_steps_per_contact) +
              " steps per contact at this impact speed, or the explicit scheme is unstable");
    require_in("touch_phase", stepping.touch_phase, 0.0, bound::closed, 1.0, bound::open);
  }

  ImpactPair<T, Law, two> pair(law, setup, steps_for_map);
  ImpactResult<T> r;
  r.kinetic_energy_in = setup.shot.kinetic_energy() + (setup.other ? setup.other->kinetic_energy() : 0);
  r.contact_dt = double(h);
  // Fixed step: back off so that the touch falls at touch_phase of the first step.
  T lead = 0;
  if constexpr (!resolved) lead = T(stepping.touch_phase) * h;
  pair.drift(-lead);

  const ContactSteps steps = step_through_contact(
      pair, h, lead, 100000L + long(100 * elastic_duration / h), law.damping.no_tension,
      first_sample, sample_interval, on_sample);
  r.steps_in_contact = steps.steps;
  r.peak_normal_force = steps.peak_normal_force;
  r.max_overlap = steps.max_overlap;
  r.contact_duration = steps.end_time;
  const auto& end = pair.state();
  const Vector3 v_out = pair.relative_velocity(end);
  // Between two spheres the line of centres turns during an oblique contact: the rebound is
  // measured along the normal at separation, the incoming speed along the normal at the touch.
  Vector3 n_end;
  T overlap_end, arm_a, arm_b;
  pair.geometry(end, overlap_end, n_end, arm_a, arm_b);
  const T vn_out = v_out.dot(n_end);
  r.cor_normal = double(vn_out / vn_in);
  const T vt_norm = vt_in.norm();
  const Vector3 t_in = vt_norm > T(0) ? Vector3(vt_in / vt_norm) : Vector3::Zero();
  // No incoming tangential speed (normal incidence): the tangential CoR is undefined (NaN).
  r.cor_tangential = vt_norm > T(1e-9) * vn_in ? double((v_out - vn_out * n_end).dot(t_in) / vt_norm)
                                               : std::numeric_limits<double>::quiet_NaN();
  r.rebound_velocity = end.a.velocity;
  r.rebound_angular_velocity = end.a.angular_velocity;
  T kinetic_energy_out = end.a.kinetic_energy();
  if constexpr (two) kinetic_energy_out += end.b.kinetic_energy();
  r.kinetic_energy_out = kinetic_energy_out;
  r.shot_after = end.a;
  if constexpr (two) r.other_after = end.b;
  r.elapsed = steps.steps * double(h) - double(lead);
  return r;
}

}  // namespace detail

/// The shot (and partner) placed at the touch for an impact at `speed` with angle of attack
/// `angle_deg` (90 = normal), against a wall (other absent) or an identical-material sphere
/// whose relative velocity is `speed`.
template <class T>
ImpactSetup<T> impact_at_touch(Body<T> shot, std::optional<Body<T>> other, const PairProperties<T>& pair,
                               double speed, double angle_deg, double normal_restitution,
                               double tangential_restitution, double friction) {
  require_positive("velocity", speed);
  require_in("angle", angle_deg, 0.0, bound::open, 90.0, bound::closed);
  require_restitution("restitution", normal_restitution);
  require_restitution("tangential_restitution", tangential_restitution);
  require_non_negative("friction", friction);
  const double a = angle_deg * std::numbers::pi / 180;
  const Eigen::Matrix<T, 3, 1> v_rel(T(speed * std::cos(a)), 0, T(-speed * std::sin(a)));
  ImpactSetup<T> s;
  s.pair = pair;
  s.normal_restitution = normal_restitution;
  s.tangential_restitution = tangential_restitution;
  s.friction = friction;
  if (other) {
    const T total = shot.mass + other->mass;
    other->position.setZero();
    shot.position = Eigen::Matrix<T, 3, 1>(0, 0, shot.radius + other->radius);
    shot.velocity = v_rel * (other->mass / total);
    other->velocity = -v_rel * (shot.mass / total);
    s.other = other;
  } else {
    shot.position = Eigen::Matrix<T, 3, 1>(0, 0, shot.radius);
    shot.velocity = v_rel;
  }
  s.shot = shot;
  return s;
}

}  // namespace peendem
