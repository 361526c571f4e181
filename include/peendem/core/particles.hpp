// peendem/core/particles.hpp: structure-of-arrays storage of spherical particles. SI units.
//
// Each vector quantity is stored component-major (all x, then all y, then all z), each
// component block aligned to 64 bytes, so SIMD kernels load lanes of one component directly.
// One particle's vector is still reachable as an Eigen expression through a strided Map.
// Removal swaps the last particle into the hole: indices change, stable ids do not.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>
#include <xsimd/xsimd.hpp>

#include "peendem/core/detail/flat_map.hpp"
#include "peendem/core/effective.hpp"
#include "peendem/core/error.hpp"

namespace peendem {

namespace detail {
/// A value no earlier call in the process returned (never 0, a new store's stamp).
inline std::uint64_t next_particle_set_stamp() noexcept {
  static std::atomic<std::uint64_t> last{0};
  return last.fetch_add(1, std::memory_order_relaxed) + 1;
}
}  // namespace detail

template <class T>
using aligned_vector = std::vector<T, xsimd::aligned_allocator<T, 64>>;

/// Three component arrays in one allocation: x block, y block, z block.
template <class T>
class Vec3Array {
public:
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  using Map = Eigen::Map<Vector3, Eigen::Unaligned, Eigen::InnerStride<>>;
  using ConstMap = Eigen::Map<const Vector3, Eigen::Unaligned, Eigen::InnerStride<>>;

  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_; }
  T* x() noexcept { return data_.data(); }
  T* y() noexcept { return data_.data() + capacity_; }
  T* z() noexcept { return data_.data() + 2 * capacity_; }
  const T* x() const noexcept { return data_.data(); }
  const T* y() const noexcept { return data_.data() + capacity_; }
  const T* z() const noexcept { return data_.data() + 2 * capacity_; }
  T* component(int c) noexcept { return data_.data() + c * capacity_; }
  const T* component(int c) const noexcept { return data_.data() + c * capacity_; }

  Map operator[](std::size_t i) noexcept {
    return Map(data_.data() + i, Eigen::InnerStride<>(static_cast<Eigen::Index>(capacity_)));
  }
  ConstMap operator[](std::size_t i) const noexcept {
    return ConstMap(data_.data() + i, Eigen::InnerStride<>(static_cast<Eigen::Index>(capacity_)));
  }

  /// Grows to hold at least n entries, keeping the first `used` entries of each component.
  void reserve(std::size_t n, std::size_t used) {
    if (n <= capacity_) return;
    constexpr std::size_t block = 64 / sizeof(T);  // keeps each component 64-byte aligned
    std::size_t cap = capacity_ ? capacity_ : block;
    while (cap < n) cap *= 2;
    aligned_vector<T> grown(3 * cap, T(0));
    for (int c = 0; c < 3; ++c)
      for (std::size_t i = 0; i < used; ++i) grown[c * cap + i] = data_[c * capacity_ + i];
    data_.swap(grown);
    capacity_ = cap;
  }
  void set(std::size_t i, const Vector3& v) noexcept { (*this)[i] = v; }
  void move(std::size_t from, std::size_t to) noexcept {
    for (int c = 0; c < 3; ++c) data_[c * capacity_ + to] = data_[c * capacity_ + from];
  }
  void fill_zero(std::size_t used) noexcept {
    for (int c = 0; c < 3; ++c)
      std::fill_n(data_.data() + c * capacity_, used, T(0));
  }

private:
  aligned_vector<T> data_;
  std::size_t capacity_ = 0;
};

/// What a new particle is made of.
template <class T = double>
struct ParticleInit {
  Eigen::Matrix<T, 3, 1> position = Eigen::Matrix<T, 3, 1>::Zero();
  Eigen::Matrix<T, 3, 1> velocity = Eigen::Matrix<T, 3, 1>::Zero();
  Eigen::Matrix<T, 3, 1> angular_velocity = Eigen::Matrix<T, 3, 1>::Zero();
  T radius = T(0);
  T mass = T(0);
  std::uint32_t material_index = 0;
};

template <class T = double>
class ParticleStore {
public:
  using scalar_type = T;
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  using id_type = std::uint64_t;

  [[nodiscard]] std::size_t size() const noexcept { return radius_.size(); }
  [[nodiscard]] bool empty() const noexcept { return radius_.empty(); }

  /// Adds a solid sphere; returns its stable id. Throws on a non-positive or non-finite radius
  /// or mass, or a non-finite position or velocity.
  id_type add(const ParticleInit<T>& p) { return add(p, next_id_); }

  /// Adds a particle under a given id (moving a particle between stores keeps its id); throws
  /// if the id is already here. Later plain adds continue above the largest id seen.
  id_type add(const ParticleInit<T>& p, id_type new_id) {
    if (index_of_id_.count(new_id))
      throw invalid_argument("id", "id = " + std::to_string(new_id) + " is already in the store");
    require_positive("radius", p.radius);
    require_positive("mass", p.mass);
    for (int c = 0; c < 3; ++c) {
      require_finite("position", p.position[c]);
      require_finite("velocity", p.velocity[c]);
      require_finite("angular_velocity", p.angular_velocity[c]);
    }
    const std::size_t i = size();
    reserve(i + 1);
    changes_ = detail::next_particle_set_stamp();
    position.set(i, p.position);
    velocity.set(i, p.velocity);
    angular_velocity.set(i, p.angular_velocity);
    force.set(i, Vector3::Zero());
    torque.set(i, Vector3::Zero());
    radius_.push_back(p.radius);
    mass_.push_back(p.mass);
    inverse_inertia_.push_back(T(1) / sphere_moment_of_inertia(p.radius, p.mass));
    material_.push_back(p.material_index);
    next_id_ = std::max(next_id_, new_id + 1);
    id_.push_back(new_id);
    index_of_id_.emplace(new_id, static_cast<std::uint32_t>(i));
    return new_id;
  }

  /// What particle i is made of and how it moves now (add(init_of(i), id(i)) recreates it).
  [[nodiscard]] ParticleInit<T> init_of(std::size_t i) const {
    ParticleInit<T> p;
    p.position = position[i];
    p.velocity = velocity[i];
    p.angular_velocity = angular_velocity[i];
    p.radius = radius_[i];
    p.mass = mass_[i];
    p.material_index = material_[i];
    return p;
  }

  /// Removes the particle at index i by moving the last particle into its place.
  void remove_at(std::size_t i) {
    if (i >= size())
      throw invalid_argument("index", "index = " + std::to_string(i) +
                                          " is outside the allowed range [0, " +
                                          std::to_string(size()) + ")");
    const std::size_t last = size() - 1;
    changes_ = detail::next_particle_set_stamp();
    index_of_id_.erase(id_[i]);
    if (i != last) {
      position.move(last, i);
      velocity.move(last, i);
      angular_velocity.move(last, i);
      force.move(last, i);
      torque.move(last, i);
      radius_[i] = radius_[last];
      mass_[i] = mass_[last];
      inverse_inertia_[i] = inverse_inertia_[last];
      material_[i] = material_[last];
      id_[i] = id_[last];
      index_of_id_[id_[i]] = static_cast<std::uint32_t>(i);
    }
    radius_.pop_back();
    mass_.pop_back();
    inverse_inertia_.pop_back();
    material_.pop_back();
    id_.pop_back();
  }

  /// Removes the particle with stable id `id`; false if there is none.
  bool remove_id(id_type id) {
    const auto it = index_of_id_.find(id);
    if (it == index_of_id_.end()) return false;
    remove_at(it->second);
    return true;
  }

  /// Index of the particle with id `id`, or size() if none.
  [[nodiscard]] std::size_t index_of(id_type id) const {
    const auto it = index_of_id_.find(id);
    return it == index_of_id_.end() ? size() : it->second;
  }

  void reserve(std::size_t n) {
    const std::size_t used = size();
    position.reserve(n, used);
    velocity.reserve(n, used);
    angular_velocity.reserve(n, used);
    force.reserve(n, used);
    torque.reserve(n, used);
  }

  /// A stamp of the particle set: every add and removal takes a new value, never used before
  /// in the process by any store, and a copy of the store keeps it. While it stays the same,
  /// every index still names the same particle; two stores with equal stamps hold the same ids
  /// at the same indices (a moved-from store aside: it is left empty, with the stamp).
  [[nodiscard]] std::uint64_t changes() const noexcept { return changes_; }

  void clear_forces() noexcept {
    force.fill_zero(size());
    torque.fill_zero(size());
  }

  // Per-particle scalars.
  [[nodiscard]] const T* radius() const noexcept { return radius_.data(); }
  [[nodiscard]] const T* mass() const noexcept { return mass_.data(); }
  [[nodiscard]] const T* inverse_inertia() const noexcept { return inverse_inertia_.data(); }
  [[nodiscard]] const id_type* id() const noexcept { return id_.data(); }
  [[nodiscard]] const std::uint32_t* material_index() const noexcept { return material_.data(); }
  [[nodiscard]] T radius(std::size_t i) const noexcept { return radius_[i]; }
  [[nodiscard]] T mass(std::size_t i) const noexcept { return mass_[i]; }
  [[nodiscard]] T inverse_inertia(std::size_t i) const noexcept { return inverse_inertia_[i]; }
  [[nodiscard]] id_type id(std::size_t i) const noexcept { return id_[i]; }
  [[nodiscard]] std::uint32_t material_index(std::size_t i) const noexcept { return material_[i]; }
  /// Particle i's kinetic energy (J), translation and rotation.
  [[nodiscard]] T kinetic_energy(std::size_t i) const noexcept {
    return T(0.5) * mass(i) * velocity[i].squaredNorm() +
           T(0.5) * angular_velocity[i].squaredNorm() / inverse_inertia(i);
  }
  /// All particles' kinetic energy (J): kinetic_energy(i) summed in xsimd batches (one
  /// partial sum a lane, added up at the end), then the tail. A sum of the same terms as the
  /// per-particle loop's, in another order (so not to the last bit).
  [[nodiscard]] T kinetic_energy() const noexcept {
    using B = xsimd::batch<T>;
    const std::size_t n = size();
    const T *vx = velocity.x(), *vy = velocity.y(), *vz = velocity.z();
    const T *wx = angular_velocity.x(), *wy = angular_velocity.y(), *wz = angular_velocity.z();
    const T *m = mass_.data(), *inverse = inverse_inertia_.data();
    B lanes(T(0));
    std::size_t i = 0;
    for (; i + B::size <= n; i += B::size) {
      const auto load = [i](const T* a) { return B::load_unaligned(a + i); };
      const B v2 = load(vx) * load(vx) + load(vy) * load(vy) + load(vz) * load(vz);
      const B w2 = load(wx) * load(wx) + load(wy) * load(wy) + load(wz) * load(wz);
      lanes += B(T(0.5)) * load(m) * v2 + B(T(0.5)) * w2 / load(inverse);
    }
    T sum = xsimd::hadd(lanes);
    for (; i < n; ++i) sum += kinetic_energy(i);
    return sum;
  }
  /// The id the next added particle receives (checkpointing restores it).
  [[nodiscard]] id_type next_id() const noexcept { return next_id_; }

  /// Checkpoint state (io/checkpoint.hpp): every particle with its id, force and torque (the
  /// next kick reads them), and the id counter.
  template <class Archive>
  void checkpoint(Archive& a) {
    std::uint64_t n = size();
    a(n);
    if constexpr (Archive::reading) {
      while (!empty()) remove_at(size() - 1);
      index_of_id_.clear();
      next_id_ = 0;
    }
    for (std::size_t i = 0; i < n; ++i) {
      ParticleInit<T> p = Archive::reading ? ParticleInit<T>{} : init_of(i);
      id_type id = Archive::reading ? 0 : id_[i];
      Vector3 f = Archive::reading ? Vector3::Zero() : Vector3(force[i]);
      Vector3 tau = Archive::reading ? Vector3::Zero() : Vector3(torque[i]);
      a(p);
      a(id);
      a(f);
      a(tau);
      if constexpr (Archive::reading) {
        add(p, id);
        force.set(i, f);
        torque.set(i, tau);
      }
    }
    a(next_id_);
  }

  // Per-particle vectors, component-major; `position[i]` is an Eigen map of particle i.
  Vec3Array<T> position, velocity, angular_velocity, force, torque;

private:
  aligned_vector<T> radius_, mass_, inverse_inertia_;
  std::vector<id_type> id_;
  std::vector<std::uint32_t> material_;
  detail::FlatMap<id_type, std::uint32_t, detail::IdHash> index_of_id_;  ///< id -> index
  id_type next_id_ = 0;
  std::uint64_t changes_ = 0;
};

}  // namespace peendem
