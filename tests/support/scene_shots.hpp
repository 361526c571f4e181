// tests/support/scene_shots.hpp: small builders the scene tests share: a scripted shot of the
// paper's size and a brute-force pair source (every pair: the reference for the cell list).
#pragma once

#include <cstdint>
#include <vector>

#include "peendem/core/effective.hpp"
#include "peendem/core/particles.hpp"
#include "peendem/emit/shot_list.hpp"
#include "peendem/spatial/pairs.hpp"

namespace peendem_test {

inline constexpr double shot_radius = 0.29e-3;  // m, the paper's shot
inline const double shot_mass = peendem::sphere_mass(shot_radius, 7800.0);

/// A shot of the paper's size emitted at `time` with the given state.
inline peendem::ScheduledShot<double> shot_at(const Eigen::Vector3d& position,
                                              const Eigen::Vector3d& velocity, double time = 0,
                                              double radius = shot_radius) {
  peendem::ScheduledShot<double> s;
  s.emission_time = time;
  s.particle.position = position;
  s.particle.velocity = velocity;
  s.particle.radius = radius;
  s.particle.mass = peendem::sphere_mass(radius, 7800.0);
  return s;
}

/// Brute-force pair source: every pair.
struct AllPairs {
  static constexpr bool needs_pairs = true;
  std::vector<std::uint32_t> first, second;
  bool update(const peendem::ParticleStore<double>& store) {
    first.clear();
    second.clear();
    for (std::uint32_t i = 0; i < store.size(); ++i)
      for (std::uint32_t j = i + 1; j < store.size(); ++j) first.push_back(i), second.push_back(j);
    return true;
  }
  [[nodiscard]] peendem::PairView pairs() const { return {first.data(), second.data(), first.size()}; }
};

}  // namespace peendem_test
