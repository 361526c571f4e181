// peendem/emit/shot_list.hpp: a fixed list of particles with emission times, for tests and
// scripted scenes. SI units (s, m, m/s, kg).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "peendem/core/error.hpp"
#include "peendem/core/particles.hpp"
#include "peendem/emit/emitter.hpp"

namespace peendem {

/// One scripted particle: its state at its emission time.
template <class T = double>
struct ScheduledShot {
  T emission_time = T(0);
  ParticleInit<T> particle;
};

/// Emits the listed particles in order of emission time (ties keep the list's order),
/// advanced ballistically under `gravity` (m/s^2, default none) to the time asked for.
template <class T = double>
class ShotList {
public:
  using scalar_type = T;
  using Vector3 = Eigen::Matrix<T, 3, 1>;

  /// Throws peendem::invalid_argument on a non-finite emission time, position or velocity, or
  /// a non-positive radius or mass.
  explicit ShotList(std::vector<ScheduledShot<T>> shots, const Vector3& gravity = Vector3::Zero())
      : shots_(std::move(shots)), gravity_(gravity) {
    for (int c = 0; c < 3; ++c) require_finite("gravity", gravity_[c]);
    for (const auto& s : shots_) {
      require_finite("emission_time", s.emission_time);
      require_positive("radius", s.particle.radius);
      require_positive("mass", s.particle.mass);
      for (int c = 0; c < 3; ++c) {
        require_finite("position", s.particle.position[c]);
        require_finite("velocity", s.particle.velocity[c]);
        require_finite("angular_velocity", s.particle.angular_velocity[c]);
      }
    }
    std::stable_sort(shots_.begin(), shots_.end(), [](const auto& a, const auto& b) {
      return a.emission_time < b.emission_time;
    });
  }

  template <class Sink>
  void emit_until(T time, Sink&& sink) {
    while (next_ < shots_.size() && shots_[next_].emission_time <= time) {
      const ScheduledShot<T>& s = shots_[next_++];
      ParticleInit<T> p = s.particle;
      const T flight = time - s.emission_time;
      p.position += flight * p.velocity + (T(0.5) * flight * flight) * gravity_;
      p.velocity += flight * gravity_;
      sink(std::as_const(p), s.emission_time);
    }
  }

  [[nodiscard]] std::size_t shots_emitted() const noexcept { return next_; }
  [[nodiscard]] std::size_t size() const noexcept { return shots_.size(); }
  [[nodiscard]] const std::vector<ScheduledShot<T>>& shots() const noexcept { return shots_; }

private:
public:
  /// Checkpoint state (io/checkpoint.hpp).
  template <class Archive>
  void checkpoint(Archive& a) {
    a(next_);
  }

private:
  std::vector<ScheduledShot<T>> shots_;
  Vector3 gravity_;
  std::size_t next_ = 0;
};

static_assert(Emitter<ShotList<double>>);
static_assert(Emitter<ShotList<float>>);

}  // namespace peendem
