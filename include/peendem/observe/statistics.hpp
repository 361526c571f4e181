// peendem/observe/statistics.hpp: running totals over contact episodes: collision counts,
// energy dissipated per kind of contact, and impact-speed statistics. SI units (m/s, J).
// Each is a separate observer (events.hpp), so a scene pays only for what it lists.
#pragma once

#include <cstddef>

#include "peendem/core/error.hpp"
#include "peendem/observe/events.hpp"

namespace peendem {

/// One collision = one contact episode.
struct CollisionCounter {
  std::size_t shot_target = 0;
  std::size_t shot_shot = 0;
  template <class T>
  void on_target_impact(const TargetImpact<T>&) noexcept {
    ++shot_target;
  }
  template <class T>
  void on_shot_collision(const ShotCollision<T>&) noexcept {
    ++shot_shot;
  }
};

/// Kinetic energy removed by finished contact episodes (J), summed per kind. Per episode it is
/// the kinetic-energy change the contact's forces caused, booked kick by kick (scene/
/// simulation.hpp): damping and friction losses plus the integrator's small non-conservation
/// of the elastic part (at ~13 steps per contact of order 1e-3 of the impact energy).
template <class T = double>
struct EnergyDissipation {
  T shot_target = T(0);
  T shot_shot = T(0);
  void on_target_impact(const TargetImpact<T>& impact) noexcept { shot_target += impact.energy_loss; }
  void on_shot_collision(const ShotCollision<T>& c) noexcept { shot_shot += c.energy_loss; }
};

/// Means of the impact speed and of its normal component, and the fraction of impacts that
/// kept at least `retained_fraction` (default the paper's 0.9) of the initial speed v_i.
template <class T = double>
class ImpactSpeedStatistics {
public:
  /// initial_speed v_i > 0 (m/s); retained_fraction in (0, 1].
  explicit ImpactSpeedStatistics(T initial_speed, T retained_fraction = T(0.9))
      : initial_speed_(initial_speed), retained_fraction_(retained_fraction) {
    require_positive("initial_speed", initial_speed);
    require_in("retained_fraction", retained_fraction, T(0), bound::open, T(1), bound::closed);
  }

  void on_target_impact(const TargetImpact<T>& impact) noexcept {
    ++impacts_;
    speed_sum_ += impact.impact_speed;
    normal_speed_sum_ += impact.normal_speed;
    retained_ += impact.impact_speed >= retained_fraction_ * initial_speed_;
  }

  [[nodiscard]] std::size_t impacts() const noexcept { return impacts_; }
  /// NaN before the first impact.
  [[nodiscard]] T mean_impact_speed() const noexcept { return speed_sum_ / T(impacts_); }
  [[nodiscard]] T mean_normal_impact_speed() const noexcept {
    return normal_speed_sum_ / T(impacts_);
  }
  [[nodiscard]] T retained_speed_fraction() const noexcept { return T(retained_) / T(impacts_); }
  [[nodiscard]] T initial_speed() const noexcept { return initial_speed_; }

private:
  T initial_speed_, retained_fraction_;
  std::size_t impacts_ = 0, retained_ = 0;
  T speed_sum_ = T(0), normal_speed_sum_ = T(0);
};

}  // namespace peendem
