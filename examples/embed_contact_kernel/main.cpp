// embed_contact_kernel: a host DEM code with its own data layout (an array of structs per grain
// and an array of {i, j} pair records) computes its contact forces with peendem's SIMD pair
// loop, in place, through the StridedParticles adaptor: no copy into peendem's ParticleStore.
// SI units. Prints the contacts, the largest force, the net force (Newton's third law: ~0) and
// the largest difference from the same forces computed on a peendem ParticleStore.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <random>
#include <vector>

#include "peendem/contact/pair_loop.hpp"
#include "peendem/core/material.hpp"

namespace host {

/// The host's grain record (its own layout: positions, velocities, ... interleaved).
struct Grain {
  double position[3];
  double velocity[3];
  double spin[3];
  double radius;
  double mass;
  double force[3];
  double torque[3];
  int tag;  // host-only data in between is fine: the adaptor uses a byte stride
};
struct Contact {
  std::uint32_t a, b;
};

/// A loose cubic lattice of 1 mm grains squeezed so that neighbours overlap a little.
std::vector<Grain> make_grains(int per_side) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Grain> g;
  const double r = 0.5e-3, spacing = 0.995e-3;
  for (int z = 0; z < per_side; ++z)
    for (int y = 0; y < per_side; ++y)
      for (int x = 0; x < per_side; ++x) {
        Grain q{};
        const int c[3] = {x, y, z};
        for (int k = 0; k < 3; ++k) {
          q.position[k] = spacing * c[k] + 2e-6 * u(rng);
          q.velocity[k] = 0.5 * u(rng);
          q.spin[k] = 50 * u(rng);
        }
        q.radius = r;
        q.mass = peendem::sphere_mass(r, 7800.0);
        g.push_back(q);
      }
  return g;
}

/// The host's own neighbour list (brute force: a small host).
std::vector<Contact> find_contacts(const std::vector<Grain>& g, double skin) {
  std::vector<Contact> c;
  for (std::uint32_t i = 0; i < g.size(); ++i)
    for (std::uint32_t j = i + 1; j < g.size(); ++j) {
      double d2 = 0;
      for (int k = 0; k < 3; ++k) d2 += std::pow(g[i].position[k] - g[j].position[k], 2);
      if (std::sqrt(d2) < g[i].radius + g[j].radius + skin) c.push_back({i, j});
    }
  return c;
}

}  // namespace host

/// The adaptor: peendem reads and accumulates straight into the host's records.
peendem::StridedParticles<double> view_of(std::vector<host::Grain>& g) {
  constexpr std::ptrdiff_t stride = sizeof(host::Grain);
  host::Grain* p = g.data();
  return {peendem::interleaved_vec3<const double>(p->position, stride),
          peendem::interleaved_vec3<const double>(p->velocity, stride),
          peendem::interleaved_vec3<const double>(p->spin, stride),
          {&p->radius, stride},
          peendem::interleaved_vec3<double>(p->force, stride),
          peendem::interleaved_vec3<double>(p->torque, stride)};
}

int main() {
  auto grains = host::make_grains(12);
  const auto contacts = host::find_contacts(grains, 0.45e-3);
  const peendem::PairList pairs{&contacts[0].a, &contacts[0].b, contacts.size(),
                                sizeof(host::Contact) / sizeof(std::uint32_t)};

  // One material pair: steel on steel, 1 mm grains, CoR 0.7, friction 0.3.
  const auto steel = peendem::Material<double>::steel();
  const double r = 0.5e-3, m = peendem::sphere_mass(r, steel.density());
  const peendem::HertzMindlinTsuji law{};
  const auto coefficients =
      law.coefficients(peendem::sphere_sphere(steel, r, m, steel, r, m), 0.7, 0.7, 0.3);
  peendem::pair_history_t<peendem::HertzMindlinTsuji, double> history(contacts.size());
  const double dt = 1e-8;

  auto view = view_of(grains);
  peendem::add_pair_forces(law, coefficients, view, pairs, history, dt);

  // The same scene in peendem's own store, for comparison.
  peendem::ParticleStore<double> store;
  for (const auto& g : grains) {
    peendem::ParticleInit<double> p;
    p.position = {g.position[0], g.position[1], g.position[2]};
    p.velocity = {g.velocity[0], g.velocity[1], g.velocity[2]};
    p.angular_velocity = {g.spin[0], g.spin[1], g.spin[2]};
    p.radius = g.radius, p.mass = g.mass;
    store.add(p);
  }
  std::vector<std::uint32_t> first, second;
  for (const auto& c : contacts) first.push_back(c.a), second.push_back(c.b);
  peendem::pair_history_t<peendem::HertzMindlinTsuji, double> history2(contacts.size());
  peendem::add_pair_forces(law, coefficients, store, {first.data(), second.data(), first.size()},
                           history2, dt);

  double max_force = 0, max_diff = 0, net[3] = {0, 0, 0};
  std::size_t touching = 0;
  for (std::size_t i = 0; i < grains.size(); ++i) {
    double f2 = 0;
    for (int k = 0; k < 3; ++k) {
      f2 += grains[i].force[k] * grains[i].force[k];
      net[k] += grains[i].force[k];
      max_diff = std::max({max_diff, std::abs(grains[i].force[k] - store.force.component(k)[i]),
                           std::abs(grains[i].torque[k] - store.torque.component(k)[i])});
    }
    max_force = std::max(max_force, std::sqrt(f2));
  }
  for (std::size_t k = 0; k < contacts.size(); ++k) touching += history.get(k).spring.x != 0;
  std::printf("grains %zu, candidate pairs %zu, in contact %zu\n", grains.size(), contacts.size(),
              touching);
  std::printf("largest contact force on a grain: %.6g N\n", max_force);
  std::printf("net force (Newton's third law): (%.3g, %.3g, %.3g) N\n", net[0], net[1], net[2]);
  std::printf("largest difference from peendem's own store: %.3g (N or N m)\n", max_diff);
  return max_diff <= 1e-12 * max_force ? 0 : 1;
}
