// Resolved shot-target contacts in the scene (SceneSettings::resolved_steps_per_contact):
// exact CoR at the paper's coarse step, the same result as integrate/binary_impact.hpp's
// resolved impact, the record of the touch, the energy ledger, and the hand-back to
// dt-sampling when another shot arrives during the contact (at the step it first touches), and
// the test that keeps a contact another shot could reach from being resolved at all.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "peendem/emit/shot_list.hpp"
#include "peendem/observe/impact_log.hpp"
#include "peendem/observe/statistics.hpp"
#include "peendem/restitution/fixed.hpp"
#include "peendem/scene/simulation.hpp"
#include "peendem/spatial/cell_list.hpp"
#include "peendem/spatial/no_pairs.hpp"
#include "support/scene_shots.hpp"

using namespace peendem;
using V3 = Eigen::Vector3d;

namespace {

constexpr double radius = 0.29e-3;
const double mass = sphere_mass(radius, 7800.0);
const Material<double> steel = Material<double>::steel();
const double rayleigh = rayleigh_time_step(radius, steel);

ScheduledShot<double> shot(const V3& position, const V3& velocity, double time = 0) {
  return peendem_test::shot_at(position, velocity, time, radius);
}

SceneSettings<double> settings(int resolved_steps, double friction = 0, std::size_t shots = 1) {
  SceneSettings<double> s;
  s.shot_limit = shots;  // the run ends when these have been emitted and have left
  s.time_step = 0.2 * rayleigh;
  s.resolved_steps_per_contact = resolved_steps;
  s.shot_target_friction = friction;
  s.domain_lower = V3(-0.05, -0.05, -0.01);
  s.domain_upper = V3(0.05, 0.05, 0.05);
  return s;
}

template <class Pairs = NoPairs, class Law = HertzMindlinExact>
auto one_shot_scene(int resolved_steps, const V3& velocity, double friction = 0, double e = 0.4,
                    Law law = {}) {
  // Start 0.37 steps' flight above the touch, so the touch falls inside a step.
  const double lead = 3.37 * 0.2 * rayleigh;
  const V3 start = V3(0, 0, radius) - lead * velocity;
  Simulation sim(settings(resolved_steps, friction), law, FixedRestitution<double>(e), Pairs{},
                 ShotList<double>({shot(start, velocity)}), ImpactLog<double>{});
  sim.run({});
  return sim;
}

}  // namespace

TEST_CASE("resolved contacts deliver the prescribed CoR at the paper's 20% Rayleigh step") {
  for (double e : {0.1, 0.4, 0.763, 0.95}) {
    CAPTURE(e);
    const V3 v(0, 0, -100);
    auto resolved = one_shot_scene(64, v, 0, e);
    const auto& log = resolved.observer<ImpactLog<double>>().records();
    REQUIRE(log.size() == 1);
    CHECK(resolved.resolved_target_impacts() == 1);
    CHECK(log[0].rebound_velocity.z() / 100.0 == doctest::Approx(e).epsilon(2e-4).scale(0));
    CHECK(log[0].normal_restitution == doctest::Approx(e));
    // The record holds the exact touch: 3.37 steps after the start.
    CHECK(log[0].time == doctest::Approx(3.37 * 0.2 * rayleigh).epsilon(1e-9).scale(0));
    CHECK(log[0].velocity.z() == doctest::Approx(-100.0));
    // Sampled by dt instead, the same scene misses a low CoR by more than 0.5 %.
    auto sampled = one_shot_scene(0, v, 0, e);
    const auto& slog = sampled.observer<ImpactLog<double>>().records();
    REQUIRE(slog.size() == 1);
    CHECK(sampled.resolved_target_impacts() == 0);
    if (e <= 0.4) CHECK(std::abs(slog[0].rebound_velocity.z() / 100.0 / e - 1) > 5e-3);
    // Energy ledger: kinetic energy now = emitted + booked work, both ways.
    for (const auto* sim : {&resolved, &sampled}) {
      CHECK(sim->kinetic_energy() ==
            doctest::Approx(sim->energy().expected_kinetic_energy()).epsilon(1e-12));  // J, absolute: both ~0 at rest
    }
  }
}

TEST_CASE("a resolved contact in the scene equals the resolved single impact") {
  // 45 degrees with friction: the scene's trajectory is binary_impact.hpp's, sample for sample.
  const V3 v(100 * std::cos(std::numbers::pi / 4), 0, -100 * std::sin(std::numbers::pi / 4));
  auto sim = one_shot_scene(64, v, 0.3);
  const auto& log = sim.observer<ImpactLog<double>>().records();
  REQUIRE(log.size() == 1);
  Body<double> b = Body<double>::solid_sphere(radius, 7800.0);
  const auto pair = sphere_wall(steel, radius, b.mass, steel);
  const auto setup = impact_at_touch(b, std::optional<Body<double>>{}, pair, 100.0, 45.0, 0.4, 0.4, 0.3);
  const double t_el = hertz_contact_duration(pair, 100 * std::sin(std::numbers::pi / 4));
  const auto r = simulate_impact(HertzMindlinExact{}, setup, ResolvedContact::for_step(0.2 * rayleigh, t_el));
  CHECK(log[0].rebound_velocity.x() == doctest::Approx(r.rebound_velocity.x()).epsilon(1e-9).scale(0));
  CHECK(log[0].rebound_velocity.z() == doctest::Approx(r.rebound_velocity.z()).epsilon(1e-9).scale(0));
  CHECK(log[0].energy_loss == doctest::Approx(r.kinetic_energy_in - r.kinetic_energy_out).epsilon(1e-9).scale(0));
  // The record's peak force and duration are the continuous-time contact's: a resolved impact
  // of 4096 steps meets them (1.4e-4, 9e-5 measured), while the 64 steps' own peak is 1.3 %
  // high.
  const double normal_speed = 100 * std::sin(std::numbers::pi / 4);
  const auto exact = continuous_wall_impact(HertzMindlinExact{}, pair, 0.4, normal_speed);
  REQUIRE(exact);
  CHECK(log[0].peak_normal_force == doctest::Approx(exact->peak_normal_force).epsilon(1e-12).scale(0));
  CHECK(log[0].duration / exact->contact_duration == doctest::Approx(1.0).epsilon(1e-12).scale(0));
  const auto fine = simulate_impact(HertzMindlinExact{}, setup,
                                    ResolvedContact::for_step(0.2 * rayleigh, t_el, 4096));
  CHECK(exact->peak_normal_force == doctest::Approx(fine.peak_normal_force).epsilon(3e-4).scale(0));
  CHECK(exact->contact_duration / fine.contact_duration == doctest::Approx(1.0).epsilon(3e-4).scale(0));
  CHECK(r.peak_normal_force / exact->peak_normal_force - 1 > 5e-3);
}

TEST_CASE("a shot that arrives during a resolved contact hands it back to dt-sampling") {
  // Shot A hits the plane; shot B is emitted just above A after A's touch and falls onto it.
  const double dt = 0.2 * rayleigh;
  const V3 va(0, 0, -20);
  const double lead = 2.5 * dt;
  const V3 a0 = V3(0, 0, radius) - lead * va;
  const double t_emit = lead + 4 * dt;  // A is 4 steps into its contact
  ShotList<double> shots({shot(a0, va), shot(V3(0, 0, 3 * radius + 1e-6), V3(0, 0, -50), t_emit)});
  Simulation sim(settings(64, 0.0, 2), HertzMindlinExact{}, FixedRestitution<double>(0.4),
                 HashedCellList<double>(0.25 * radius), std::move(shots), ImpactLog<double>{},
                 CollisionCounter{});
  sim.run({});
  CHECK(sim.aborted_resolved_contacts() >= 1);
  CHECK(sim.observer<CollisionCounter>().shot_shot >= 1);
  CHECK(sim.kinetic_energy() == doctest::Approx(sim.energy().expected_kinetic_energy()).epsilon(1e-12));  // J, absolute: ~0 at the end
  const auto& log = sim.observer<ImpactLog<double>>().records();
  REQUIRE(!log.empty());
  CHECK(log[0].time == doctest::Approx(lead).epsilon(1e-9).scale(0));  // A's record keeps its touch
  for (const auto& r : log) CHECK(std::isfinite(r.rebound_velocity.norm()));
}

TEST_CASE("the hand-back happens at the step the arriving shot first touches") {
  // The scene above, stepped by hand: after each step the store holds the positions its force
  // evaluation saw, so at the first step where B overlaps A, A's contact must be back already
  // (a check that read the previous step's touching pairs would hand it back a step late).
  const double dt = 0.2 * rayleigh;
  const V3 va(0, 0, -20);
  const double lead = 2.5 * dt;
  const V3 a0 = V3(0, 0, radius) - lead * va;
  ShotList<double> shots({shot(a0, va), shot(V3(0, 0, 3 * radius + 1e-6), V3(0, 0, -50),
                                             lead + 4 * dt)});
  Simulation sim(settings(64, 0.0, 2), HertzMindlinExact{}, FixedRestitution<double>(0.4),
                 HashedCellList<double>(0.25 * radius), std::move(shots), ImpactLog<double>{});
  bool touched = false;
  for (int k = 0; k < 400 && !touched; ++k) {
    sim.step();
    const auto& p = sim.particles();
    if (p.size() < 2) continue;
    touched = (V3(p.position[0]) - V3(p.position[1])).norm() < 2 * radius;
    CAPTURE(k);
    CHECK(sim.aborted_resolved_contacts() == (touched ? 1u : 0u));
  }
  CHECK(touched);
}

TEST_CASE("a shot that another could reach during its contact is not resolved; one beyond is") {
  // Shot A falls onto the plane at 20 m/s; shot B rests beside its touch point. A's contact is
  // resolved only if B cannot close their gap within the contact's horizon at their relative
  // speed: twice the Hertz duration at 20 m/s plus two steps. B is placed at 0.7 and at 1.3
  // times that reach, and at three places in the store among resting shots far above (in the
  // first and second batch of the batched test, and in its scalar tail).
  const double dt = 0.2 * rayleigh, speed = 20;
  const auto pair = sphere_wall(steel, radius, mass, steel);
  const double reach = speed * (2 * hertz_impact(pair, speed).contact_duration + 2 * dt);
  const V3 va(0, 0, -speed);
  const double lead = 3.37 * dt, rise = 1e-4;  // B's centre is `rise` above A's at the touch
  for (const double fraction : {0.7, 1.3})
    for (const std::size_t b_index : {0u, 5u, 8u}) {
      CAPTURE(fraction);
      CAPTURE(b_index);
      const double centres = 2 * radius + fraction * reach;
      std::vector<ScheduledShot<double>> list;
      for (std::size_t k = 0; k < 8; ++k)  // resting far above: never within reach
        list.push_back(shot(V3(-8e-3 + 2e-3 * double(k), 0, 0.01), V3::Zero()));
      list.insert(list.begin() + std::ptrdiff_t(b_index),
                  shot(V3(std::sqrt(centres * centres - rise * rise), 0, radius + rise),
                       V3::Zero()));
      list.push_back(shot(V3(0, 0, radius) - lead * va, va));  // A
      const auto s = settings(64, 0.0, list.size());  // (before the list is moved)
      Simulation sim(s, HertzMindlinExact{}, FixedRestitution<double>(0.4),
                     HashedCellList<double>(0.25 * radius), ShotList<double>(std::move(list)),
                     ImpactLog<double>{});
      sim.run({.simulated_time = lead + 10e-6});
      REQUIRE(sim.observer<ImpactLog<double>>().records().size() == 1);  // A's one impact
      CHECK(sim.resolved_target_impacts() == (fraction < 1 ? 0u : 1u));
    }
}

TEST_CASE("resolved_steps_per_contact: 0 (off) or 8..100000") {
  auto bad = settings(4);
  CHECK_THROWS_WITH_AS(Simulation(bad, HertzExact{}, FixedRestitution<double>(0.4), NoPairs{},
                                  ShotList<double>({}), ImpactLog<double>{}),
                       doctest::Contains("resolved_steps_per_contact"), peendem::invalid_argument);
  CHECK_NOTHROW(Simulation(settings(0), HertzExact{}, FixedRestitution<double>(0.4), NoPairs{},
                           ShotList<double>({}), ImpactLog<double>{}));
}
