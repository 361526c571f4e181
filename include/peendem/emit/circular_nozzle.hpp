// peendem/emit/circular_nozzle.hpp: shots leaving a circular nozzle at a given mass flow rate.
// SI units: m, s, kg, m/s, kg/s; angles in degrees.
//
// The paper's nozzle (Murugaratnam & Utili, sec. 2): inner diameter d_n, distance d to the
// target, angle of attack theta, mass flow rate m_dot, shot speed v_i. Shots leave at the rate
// m_dot / m_shot, as a Poisson process (exponential inter-arrival times) or regularly.
//
// Geometry. The target plane has unit normal n (default +z, pointing to the side the shots
// come from) and contains `target_point` (default the origin). Placed by aim, the nozzle axis
// a (the direction shots travel) lies in the plane spanned by n and `azimuth_direction`
// (default +x, so the x-z plane) and makes the angle of attack theta with the target plane:
//   a = cos(theta) u - sin(theta) n,   u = azimuth_direction projected into the plane,
//   exit centre = target_point - d a,   so d is measured along the axis (the stand-off).
// theta = 90 gives a = -n exactly. Alternatively the exit centre and the axis are given.
//
// Exit disc. Shot centres are uniform over the disc of radius d_n/2 - R perpendicular to the
// axis at the exit centre (the whole shot fits in the bore). A new shot must not overlap any
// shot emitted earlier: the nozzle keeps its own list of recent shots, advanced ballistically
// to the new shot's emission time, and drops those more than one shot diameter downstream of
// the exit plane (they can no longer touch a new shot; a gravity strong enough to turn a shot
// back within that diameter is not handled). A position is resampled up to `placement_tries`
// times; if all fail, the shot's emission is deferred by R/v and tried again, and the
// following shots keep their own schedule (a shot is never emitted before its predecessor),
// so the long-run rate stays m_dot / m_shot. `deferred_placements()` counts the deferrals.
//
// Directions are uniform in the solid angle of the cone of half-angle `divergence_half_angle`
// around the axis; speeds are v (1 + s z), z a standard normal truncated to |z| <= 3 and to
// positive speeds, s = `speed_spread`.
//
// Determinism. The engine is std::mt19937_64 (its sequence is fixed by the standard) and the
// variates come from emit/detail/random.hpp, not from the implementation-defined std::
// distributions. The nozzle's clock, geometry and sampling run in double whatever T is, so a
// float scene's emission times do not drift over long runs. What is emitted does not depend
// on how the calls to emit_until split the time axis.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "peendem/core/effective.hpp"
#include "peendem/core/error.hpp"
#include "peendem/core/particles.hpp"
#include "peendem/emit/detail/random.hpp"
#include "peendem/emit/emitter.hpp"

namespace peendem {

enum class EmissionTiming {
  poisson,  ///< exponential inter-arrival times with mean m_shot / m_dot
  regular   ///< shot k leaves at start_time + k m_shot / m_dot, k = 1, 2, ...
};

/// Inputs of CircularNozzle. Fields without a default are NaN and must be set; the
/// constructor names any that is missing or out of range.
template <class T = double>
struct CircularNozzleParameters {
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  static constexpr T unset = std::numeric_limits<T>::quiet_NaN();

  T inner_diameter = unset;  ///< d_n (m); must exceed the shot diameter
  T shot_radius = unset;     ///< R (m)
  T shot_density = unset;    ///< rho (kg/m^3); shot mass = 4/3 pi R^3 rho
  T mass_flow_rate = unset;  ///< m_dot (kg/s)
  T speed = unset;           ///< v_i (m/s), the mean exit speed

  // Placement (a), by aim: set both, leave exit_point and axis empty.
  T distance = unset;         ///< d (m), exit centre to target_point along the axis
  T angle_of_attack = unset;  ///< theta (deg) in (0, 90], between axis and target plane
  Vector3 azimuth_direction = Vector3::UnitX();  ///< in-plane direction the shots travel in
  // Placement (b), explicit: set both, leave distance and angle_of_attack NaN.
  std::optional<Vector3> exit_point;  ///< exit centre (m), on the side n points to
  std::optional<Vector3> axis;        ///< travel direction (any length), must point to the plane

  Vector3 target_point = Vector3::Zero();      ///< a point of the target plane (m)
  Vector3 target_normal = Vector3::UnitZ();    ///< target plane normal (any length)

  T divergence_half_angle = T(0);  ///< cone half-angle (deg) in [0, 90)
  T speed_spread = T(0);           ///< std dev of the speed / speed, in [0, 1)
  EmissionTiming timing = EmissionTiming::poisson;
  std::uint64_t seed = 1;
  Vector3 gravity = Vector3::Zero();  ///< m/s^2, for the ballistic advance; match the scene's
  T start_time = T(0);                ///< s; the first shot leaves after this time
  std::uint32_t material_index = 0;
  int placement_tries = 32;  ///< positions tried per shot before its emission is deferred
};

/// The paper's nozzle: d_n = 8 mm, 0.58 mm steel shot (7800 kg/m^3), 9.25 kg/min, d = 20 mm.
template <class T = double>
CircularNozzleParameters<T> paper_nozzle_parameters(T speed = T(100), T angle_of_attack = T(90)) {
  CircularNozzleParameters<T> p;
  p.inner_diameter = T(8e-3);
  p.shot_radius = T(0.29e-3);
  p.shot_density = T(7800);
  p.mass_flow_rate = T(9.25) / T(60);
  p.speed = speed;
  p.distance = T(20e-3);
  p.angle_of_attack = angle_of_attack;
  return p;
}

template <class T = double>
class CircularNozzle {
public:
  using scalar_type = T;
  using Vector3 = Eigen::Matrix<T, 3, 1>;

  explicit CircularNozzle(const CircularNozzleParameters<T>& p) : parameters_(p) {
    require_positive("inner_diameter", p.inner_diameter);
    require_positive("shot_radius", p.shot_radius);
    require_positive("shot_density", p.shot_density);
    require_positive("mass_flow_rate", p.mass_flow_rate);
    require_positive("speed", p.speed);
    require_in("inner_diameter", p.inner_diameter, T(2) * p.shot_radius, bound::open,
               std::numeric_limits<T>::infinity(), bound::open);
    require_in("divergence_half_angle", p.divergence_half_angle, T(0), bound::closed, T(90),
               bound::open);
    require_in("speed_spread", p.speed_spread, T(0), bound::closed, T(1), bound::open);
    require_finite("start_time", p.start_time);
    if (p.placement_tries < 1)
      detail::throw_out_of_range("placement_tries", std::to_string(p.placement_tries),
                                 "[1, inf)");
    for (int c = 0; c < 3; ++c) {
      require_finite("gravity", p.gravity[c]);
      require_finite("target_point", p.target_point[c]);
    }
    const V3 normal = unit("target_normal", p.target_normal.template cast<double>());
    const V3 target = p.target_point.template cast<double>();

    if (p.exit_point || p.axis) {
      if (!p.exit_point || !p.axis)
        throw invalid_argument(p.exit_point ? "axis" : "exit_point",
                               "exit_point and axis must be given together");
      if (!std::isnan(p.distance) || !std::isnan(p.angle_of_attack))
        throw invalid_argument("exit_point",
                               "give either exit_point and axis, or distance and "
                               "angle_of_attack, not both");
      for (int c = 0; c < 3; ++c) require_finite("exit_point", (*p.exit_point)[c]);
      axis_ = unit("axis", p.axis->template cast<double>());
      exit_point_ = p.exit_point->template cast<double>();
      const double height = (exit_point_ - target).dot(normal);
      if (!(height > 0.0))
        throw invalid_argument("exit_point", "exit_point is at height " +
                                                 detail::format_value(height) +
                                                 " m above the target plane; allowed range "
                                                 "(0, inf): it must lie on the side "
                                                 "target_normal points to");
      const double cosine = axis_.dot(normal);
      if (!(cosine < 0.0))
        throw invalid_argument("axis", "axis does not point toward the target plane: "
                                       "axis . target_normal / |axis| = " +
                                           detail::format_value(cosine) +
                                           " is outside the allowed range [-1, 0)");
    } else {
      require_positive("distance", p.distance);
      require_in("angle_of_attack", p.angle_of_attack, T(0), bound::open, T(90), bound::closed);
      if (p.angle_of_attack == T(90)) {
        axis_ = -normal;
      } else {
        const V3 azimuth = p.azimuth_direction.template cast<double>();
        const V3 in_plane = azimuth - azimuth.dot(normal) * normal;
        if (!(in_plane.norm() > 1e-9 * azimuth.norm()))
          throw invalid_argument("azimuth_direction",
                                 "azimuth_direction must be finite and not parallel to "
                                 "target_normal (its in-plane part has length " +
                                     detail::format_value(in_plane.norm()) + ")");
        const double theta = double(p.angle_of_attack) * std::numbers::pi / 180.0;
        axis_ = std::cos(theta) * in_plane.normalized() - std::sin(theta) * normal;
      }
      exit_point_ = target - double(p.distance) * axis_;
    }
    // Any orthonormal pair spanning the exit disc: cross with the world axis least aligned.
    Eigen::Index least;
    axis_.cwiseAbs().minCoeff(&least);
    disc_u_ = axis_.cross(V3::Unit(least)).normalized();
    disc_v_ = axis_.cross(disc_u_);

    shot_mass_ = sphere_mass(p.shot_radius, p.shot_density);
    radius_ = double(p.shot_radius);
    disc_radius_ = 0.5 * double(p.inner_diameter) - radius_;
    speed_ = double(p.speed);
    emission_interval_ = sphere_mass(double(p.shot_radius), double(p.shot_density)) /
                         double(p.mass_flow_rate);
    cos_divergence_ = std::cos(double(p.divergence_half_angle) * std::numbers::pi / 180.0);
    gravity_ = p.gravity.template cast<double>();
    engine_.seed(p.seed);
    scheduled_time_ = double(p.start_time);
    last_emission_time_ = -std::numeric_limits<double>::infinity();
  }

  /// Emits every shot with emission time <= time, in emission order, as
  /// sink(const ParticleInit<T>&, T emission_time), advanced ballistically to `time`.
  template <class Sink>
  void emit_until(T time, Sink&& sink) {
    const double until = double(time);
    for (;;) {
      if (!pending_) schedule_next();
      if (pending_time_ > until) return;
      if (!try_place()) {
        pending_time_ += radius_ / speed_;
        ++deferred_placements_;
        if (++deferrals_of_pending_ > 100000)
          throw simulation_error("CircularNozzle: the exit disc stayed blocked for 100000 "
                                 "deferrals of one shot at t = " +
                                 detail::format_value(pending_time_) + " s");
        continue;
      }
      const Shot shot{pending_position_, sample_velocity(), pending_time_};
      recent_.push_back(shot);
      last_emission_time_ = shot.time;
      pending_ = false;
      ++shots_emitted_;
      const double flight = until - shot.time;
      ParticleInit<T> init;
      init.position = (shot.position + flight * shot.velocity +
                       (0.5 * flight * flight) * gravity_).template cast<T>();
      init.velocity = (shot.velocity + flight * gravity_).template cast<T>();
      init.radius = parameters_.shot_radius;
      init.mass = shot_mass_;
      init.material_index = parameters_.material_index;
      sink(std::as_const(init), T(shot.time));
    }
  }

  [[nodiscard]] std::size_t shots_emitted() const noexcept { return shots_emitted_; }
  /// Times a shot's emission was postponed by R/v because the exit disc was blocked.
  [[nodiscard]] std::size_t deferred_placements() const noexcept { return deferred_placements_; }
  /// m_dot / m_shot (1/s).
  [[nodiscard]] T emission_rate() const noexcept { return T(1.0 / emission_interval_); }
  [[nodiscard]] T shot_mass() const noexcept { return shot_mass_; }
  /// Centre of the exit disc (m).
  [[nodiscard]] Vector3 exit_point() const { return exit_point_.template cast<T>(); }
  /// Unit travel direction of a shot without divergence.
  [[nodiscard]] Vector3 axis() const { return axis_.template cast<T>(); }
  /// Radius of the disc the shot centres are drawn from, d_n/2 - R (m).
  [[nodiscard]] T exit_disc_radius() const noexcept { return T(disc_radius_); }
  [[nodiscard]] const CircularNozzleParameters<T>& parameters() const noexcept {
    return parameters_;
  }

private:
  using V3 = Eigen::Vector3d;
  struct Shot {
    V3 position, velocity;  // at emission
    double time;
  };

  static V3 unit(const char* name, const V3& v) {
    const double length = v.norm();
    if (!(std::isfinite(length) && length > 0.0))
      throw invalid_argument(name, std::string(name) + " has length " +
                                       detail::format_value(length) +
                                       "; allowed range (0, inf), finite");
    return v / length;
  }

  // Draws the schedule time of the next shot; it leaves no earlier than its predecessor.
  void schedule_next() {
    if (parameters_.timing == EmissionTiming::regular) {
      ++schedule_index_;
      scheduled_time_ =
          double(parameters_.start_time) + double(schedule_index_) * emission_interval_;
    } else {
      scheduled_time_ += detail::exponential_1(engine_) * emission_interval_;
    }
    pending_time_ = std::max(scheduled_time_, last_emission_time_);
    pending_ = true;
    deferrals_of_pending_ = 0;
  }

  // Samples an exit position clear of the recent shots at pending_time_.
  bool try_place() {
    const double t = pending_time_;
    const double diameter = 2.0 * radius_;
    std::vector<V3>& near = near_positions_;
    near.clear();
    std::erase_if(recent_, [&](const Shot& s) {
      const double flight = t - s.time;
      const V3 x = s.position + flight * s.velocity + (0.5 * flight * flight) * gravity_;
      if ((x - exit_point_).dot(axis_) > diameter) return true;
      near.push_back(x);
      return false;
    });
    for (int attempt = 0; attempt < parameters_.placement_tries; ++attempt) {
      const detail::DiscPoint d = detail::uniform_in_unit_disc(engine_);
      const V3 x = exit_point_ + disc_radius_ * (d.x * disc_u_ + d.y * disc_v_);
      const bool clear = std::none_of(near.begin(), near.end(), [&](const V3& other) {
        return (x - other).squaredNorm() < diameter * diameter;
      });
      if (clear) {
        pending_position_ = x;
        return true;
      }
    }
    return false;
  }

  V3 sample_velocity() {
    V3 direction = axis_;
    if (cos_divergence_ < 1.0) {
      // cos(alpha) uniform on [cos(beta), 1] is uniform in solid angle; the azimuth comes from
      // a disc point's direction.
      const double cos_alpha = 1.0 - detail::uniform_01(engine_) * (1.0 - cos_divergence_);
      const double sin_alpha = std::sqrt(std::max(0.0, 1.0 - cos_alpha * cos_alpha));
      detail::DiscPoint d{};
      do d = detail::uniform_in_unit_disc(engine_);
      while (d.radius_squared == 0.0);
      const double r = std::sqrt(d.radius_squared);
      direction = cos_alpha * axis_ + sin_alpha * ((d.x / r) * disc_u_ + (d.y / r) * disc_v_);
    }
    double speed = speed_;
    const double spread = double(parameters_.speed_spread);
    if (spread > 0.0) {
      double z;
      do z = detail::standard_normal(engine_);
      while (std::abs(z) > 3.0 || !(1.0 + spread * z > 0.0));
      speed *= 1.0 + spread * z;
    }
    return speed * direction;
  }

public:
  /// Checkpoint state (io/checkpoint.hpp): the engine and the schedule; the parameters are
  /// the constructor's.
  template <class Archive>
  void checkpoint(Archive& a) {
    a(engine_);
    a(scheduled_time_);
    a(last_emission_time_);
    a(pending_time_);
    a(pending_position_);
    a(pending_);
    a(schedule_index_);
    a(deferrals_of_pending_);
    a(shots_emitted_);
    a(deferred_placements_);
    a(recent_);
  }

private:
  CircularNozzleParameters<T> parameters_;
  V3 exit_point_, axis_, disc_u_, disc_v_, gravity_;
  T shot_mass_{};
  double radius_{}, disc_radius_{}, speed_{}, emission_interval_{}, cos_divergence_{};
  detail::emit_engine engine_;
  double scheduled_time_{}, last_emission_time_{}, pending_time_{};
  V3 pending_position_ = V3::Zero();
  bool pending_ = false;
  std::uint64_t schedule_index_ = 0;
  std::size_t deferrals_of_pending_ = 0;
  std::size_t shots_emitted_ = 0, deferred_placements_ = 0;
  std::vector<Shot> recent_;
  std::vector<V3> near_positions_;
};

static_assert(Emitter<CircularNozzle<double>>);
static_assert(Emitter<CircularNozzle<float>>);

}  // namespace peendem
