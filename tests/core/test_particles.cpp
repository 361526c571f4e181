// Structure-of-arrays particle storage: add, swap-remove, stable ids, Eigen maps.
#include <doctest/doctest.h>

#include <map>
#include <random>

#include "peendem/core/particles.hpp"

using Store = peendem::ParticleStore<double>;
using V3 = Eigen::Vector3d;

namespace {
peendem::ParticleInit<double> particle(double k) {
  peendem::ParticleInit<double> p;
  p.position = V3(k, 2 * k, 3 * k);
  p.velocity = V3(-k, 0.5 * k, 7.0);
  p.angular_velocity = V3(0, 0, k);
  p.radius = 1e-3 * (1 + k);
  p.mass = 1e-6 * (1 + k);
  p.material_index = static_cast<std::uint32_t>(k) % 3;
  return p;
}
}  // namespace

TEST_CASE("add stores every field and Eigen maps read and write one particle") {
  Store s;
  const auto id0 = s.add(particle(0));
  const auto id1 = s.add(particle(1));
  CHECK(id0 != id1);
  CHECK(s.size() == 2);
  CHECK(s.position[1] == V3(1, 2, 3));
  CHECK(s.velocity[1] == V3(-1, 0.5, 7));
  CHECK(s.radius(1) == doctest::Approx(2e-3));
  CHECK(s.inverse_inertia(1) == doctest::Approx(1.0 / (0.4 * 2e-6 * 4e-6)));
  s.velocity[0] += V3(1, 1, 1);
  CHECK(s.velocity.x()[0] == doctest::Approx(1.0));
  CHECK(s.velocity.z()[0] == doctest::Approx(8.0));
  CHECK(reinterpret_cast<std::uintptr_t>(s.position.y()) % 64 == 0);
}

TEST_CASE("swap-remove keeps ids and data consistent over random adds and removes") {
  Store s;
  std::map<Store::id_type, double> alive;  // id -> the k it was made from
  std::mt19937_64 rng(42);
  double k = 0;
  for (int step = 0; step < 4000; ++step) {
    if (s.empty() || rng() % 3 != 0) {
      alive[s.add(particle(k))] = k;
      k += 1;
    } else {
      const std::size_t i = rng() % s.size();
      alive.erase(s.id(i));
      s.remove_at(i);
    }
  }
  REQUIRE(s.size() == alive.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double kk = alive.at(s.id(i));
    CHECK(s.index_of(s.id(i)) == i);
    CHECK(s.position[i] == particle(kk).position);
    CHECK(s.velocity[i] == particle(kk).velocity);
    CHECK(s.mass(i) == particle(kk).mass);
    CHECK(s.material_index(i) == particle(kk).material_index);
  }
  const auto gone = s.id(0);
  CHECK(s.remove_id(gone));
  CHECK_FALSE(s.remove_id(gone));
  CHECK(s.index_of(gone) == s.size());
}

TEST_CASE("add rejects bad particles") {
  Store s;
  auto p = particle(1);
  p.radius = -1;
  CHECK_THROWS_WITH_AS(s.add(p), doctest::Contains("radius"), peendem::invalid_argument);
  p = particle(1);
  p.mass = 0;
  CHECK_THROWS_WITH_AS(s.add(p), doctest::Contains("mass"), peendem::invalid_argument);
  p = particle(1);
  p.velocity.x() = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH_AS(s.add(p), doctest::Contains("velocity"), peendem::invalid_argument);
  CHECK_THROWS_AS(s.remove_at(0), peendem::invalid_argument);
  CHECK(s.empty());
}

TEST_CASE("float storage") {
  peendem::ParticleStore<float> s;
  peendem::ParticleInit<float> p;
  p.radius = 1e-3f;
  p.mass = 1e-6f;
  s.add(p);
  CHECK(s.radius(0) == 1e-3f);
}

TEST_CASE("total kinetic energy: every particle's translation and spin, for any count") {
  // Against the closed form 1/2 m v^2 + 1/2 (2/5 m r^2) w^2 of each particle, for counts that
  // fill no batch, whole batches, and batches with a tail (and after a removal).
  const std::size_t lanes = xsimd::batch<double>::size;
  for (std::size_t n = 0; n <= 3 * lanes + 1; ++n) {
    CAPTURE(n);
    Store s;
    double expected = 0;
    for (std::size_t k = 0; k < n; ++k) {
      const auto p = particle(double(k));
      s.add(p);
      const double inertia = 0.4 * p.mass * p.radius * p.radius;
      expected += 0.5 * p.mass * p.velocity.squaredNorm() +
                  0.5 * inertia * p.angular_velocity.squaredNorm();
    }
    CHECK(s.kinetic_energy() == doctest::Approx(expected).epsilon(1e-14));
    if (n == 0) {
      CHECK(s.kinetic_energy() == 0.0);
      continue;
    }
    const double first = s.kinetic_energy(0);
    s.remove_at(0);
    CHECK(s.kinetic_energy() == doctest::Approx(expected - first).epsilon(1e-14));
  }
}
