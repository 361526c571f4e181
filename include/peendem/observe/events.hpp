// peendem/observe/events.hpp: what the time loop tells observers when a contact episode ends.
// SI units (s, m, m/s, N, J); angles in degrees.
//
// One event per contact episode: an episode starts at the first step whose force evaluation
// finds the bodies overlapping and ends at the first evaluation that finds them apart. The
// "impact" values are those at the episode's first step: the half-step velocity the force is
// evaluated with (with no other force acting before the touch, exactly the incoming velocity).
//
// An observer is any value type with any of these members (each optional, found by `requires`):
//   void on_target_impact(const TargetImpact<T>&)    after each shot-target episode
//   void on_shot_collision(const ShotCollision<T>&)  after each shot-shot episode
// An observer without a hook costs nothing in the loop (`if constexpr`).
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace peendem {

/// One shot-target contact episode.
template <class T = double>
struct TargetImpact {
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  std::uint64_t shot_id = 0;
  T time = T(0);                       ///< time of the episode's first step (s)
  Vector3 point = Vector3::Zero();     ///< shot centre projected on the target surface (m)
  Vector3 velocity = Vector3::Zero();  ///< shot centre velocity at impact (m/s)
  T impact_speed = T(0);               ///< |velocity| (m/s)
  T normal_speed = T(0);               ///< approach speed along the target normal (m/s), > 0
  T tangential_speed = T(0);           ///< in-plane speed (m/s)
  T impact_angle = T(90);              ///< between velocity and surface (deg), 90 = normal
  T peak_normal_force = T(0);          ///< largest sampled normal force of the episode (N)
  std::uint32_t spot_count = 0;        ///< earlier impacts at this spot (0 unless counted)
  T normal_restitution = T(0);         ///< CoR fixed at contact start
  T tangential_restitution = T(0);
  T duration = T(0);                   ///< steps in contact times dt (s)
  T energy_loss = T(0);                ///< kinetic energy the contact took from the shot (J)
  Vector3 rebound_velocity = Vector3::Zero();  ///< velocity when the episode ended (m/s)
};

/// One shot-shot contact episode (a and b: the pair's ids, a < b).
template <class T = double>
struct ShotCollision {
  std::uint64_t id_a = 0, id_b = 0;
  T time = T(0);               ///< time of the episode's first step (s)
  T normal_speed = T(0);       ///< relative approach speed along the line of centres (m/s)
  T peak_normal_force = T(0);  ///< N
  T duration = T(0);           ///< s
  T energy_loss = T(0);        ///< kinetic energy the contact took from both shots (J)
};

}  // namespace peendem
