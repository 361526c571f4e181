// Multi-rate stepping (integrate/multi_rate.hpp, SceneSettings::multi_rate): free shots fly
// macro steps ballistically, the rest take the fine step. Checked against fixed stepping of the
// same scene: impacts of a free stream at the same times and velocities, a collision across
// many macro steps with the same outcome (also with more shots active than the free shots'
// certificates serve, and between shots freed while that many were), a blow passed down a
// row within a macro step, pairs closing head-on from every phase of a macro step, determinism,
// shots that must wait at the nozzle, the speed cap's diagnostic, the settings' ranges, and
// ballistic jumps within a macro step against taking every fine step, over resolved contacts
// and over emissions (the kinetic-energy ledger under multi-rate stepping:
// tests/scene/test_simulation.cpp).
#include <doctest/doctest.h>

#include <cmath>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "peendem/emit/circular_nozzle.hpp"
#include "peendem/emit/shot_list.hpp"
#include "peendem/observe/impact_log.hpp"
#include "peendem/observe/statistics.hpp"
#include "peendem/restitution/fixed.hpp"
#include "peendem/restitution/impact_count_table.hpp"
#include "peendem/scene/simulation.hpp"
#include "peendem/spatial/cell_list.hpp"
#include "peendem/spatial/no_pairs.hpp"
#include "support/invalid_argument.hpp"
#include "support/scene_shots.hpp"

using namespace peendem;
using peendem_test::AllPairs;
using peendem_test::shot_at;
using peendem_test::shot_mass;
using peendem_test::shot_radius;
using V3 = Eigen::Vector3d;

namespace {

#ifdef PEENDEM_SANITIZE
constexpr std::size_t scale_shots = 10;
#else
constexpr std::size_t scale_shots = 150;
#endif

const double rayleigh = rayleigh_time_step(shot_radius, Material<double>::steel());

SceneSettings<double> nozzle_settings(std::size_t shots, int substeps) {
  SceneSettings<double> s;
  s.time_step = 0.2 * rayleigh;
  s.target = Rectangle<double>(V3::Zero(), V3::UnitZ(), V3::UnitX(), 15e-3, 15e-3);
  s.domain_lower = V3(-30e-3, -30e-3, -1e-3);
  s.domain_upper = V3(30e-3, 30e-3, 21e-3);
  s.shot_limit = shots;
  s.multi_rate.substeps = substeps;
  return s;
}

/// The impact log of a free stream (no shot-shot contacts), by shot id; on the rectangle, or
/// on the top face of the paper's 30 mm cube (a Box, whose gap the multi-rate sort takes in
/// xsimd batches).
std::map<std::uint64_t, TargetImpact<double>> free_stream(int substeps, bool jumps = true,
                                                          std::uint64_t* fine_steps = nullptr,
                                                          bool box = false) {
  auto p = paper_nozzle_parameters<double>(100.0, 60.0);
  p.seed = 4;
  auto settings = nozzle_settings(scale_shots, substeps);
  settings.multi_rate.ballistic_jumps = jumps;
  if (box) settings.target = Box<double>(V3(-15e-3, -15e-3, -30e-3), V3(15e-3, 15e-3, 0));
  Simulation sim(settings, HertzMindlinExact{}, FixedRestitution<double>(0.4), NoPairs{},
                 CircularNozzle<double>(p), ImpactLog<double>{});
  CHECK(sim.run({}) == StopReason::drained);
  if (fine_steps) *fine_steps = sim.fine_particle_steps();
  std::map<std::uint64_t, TargetImpact<double>> by_id;
  for (const auto& r : sim.observer<ImpactLog<double>>().records()) by_id[r.shot_id] = r;
  return by_id;
}

/// One vector of every shot (its velocity, its position), free or active, by id.
template <class Sim>
std::map<std::uint64_t, V3> by_id(const Sim& sim, Vec3Array<double> ParticleStore<double>::*of) {
  std::map<std::uint64_t, V3> value;
  for (const ParticleStore<double>* store : {&sim.particles(), &sim.ballistic_particles()})
    for (std::size_t i = 0; i < store->size(); ++i) value[store->id(i)] = (store->*of)[i];
  return value;
}
template <class Sim>
std::map<std::uint64_t, V3> velocities_by_id(const Sim& sim) {
  return by_id(sim, &ParticleStore<double>::velocity);
}
template <class Sim>
std::map<std::uint64_t, V3> positions_by_id(const Sim& sim) {
  return by_id(sim, &ParticleStore<double>::position);
}

/// Every shot of `fixed` has the same velocity in `other`, to 1e-9 of 100 m/s (the same shots).
void check_same_velocities(const std::map<std::uint64_t, V3>& other,
                           const std::map<std::uint64_t, V3>& fixed) {
  REQUIRE(other.size() == fixed.size());
  for (const auto& entry : fixed) {
    const std::uint64_t id = entry.first;  // (clang 14 cannot capture a structured binding)
    CAPTURE(id);
    CHECK((other.at(id) - entry.second).norm() <= 1e-9 * 100);
  }
}

}  // namespace

TEST_CASE("a free stream: the same impacts as fixed stepping, at the emitted velocity") {
  for (const bool box : {false, true}) {  // the rectangle, the cube's top face
    CAPTURE(box);
    const auto fixed = free_stream(0, true, nullptr, box);
    for (const auto& setting : {std::pair{2, true}, {16, true}, {64, true}, {64, false}}) {
      // (Named copies: CAPTURE's lambda may not capture structured bindings in clang 14.)
      const int substeps = setting.first;
      const bool jumps = setting.second;
      CAPTURE(substeps);
      CAPTURE(jumps);
      const auto multi = free_stream(substeps, jumps, nullptr, box);
      REQUIRE(fixed.size() == scale_shots);
      REQUIRE(multi.size() == fixed.size());
      for (const auto& [id, f] : fixed) {
        const auto& m = multi.at(id);
        CHECK(m.velocity == f.velocity);  // free flight leaves it exactly as emitted
        CHECK(std::abs(m.time - f.time) <= 1e-12 * f.time);
        CHECK((m.point - f.point).norm() <= 1e-12);
        CHECK((m.rebound_velocity - f.rebound_velocity).norm() <= 1e-9 * f.impact_speed);
        CHECK(m.peak_normal_force ==
              doctest::Approx(f.peak_normal_force).epsilon(1e-9).scale(0));
      }
    }
  }
}

TEST_CASE("ballistic jumps: fewer fine steps, the impacts of the steps they skip") {
  // The shots near the target fly ballistically up to two fine steps before they touch, so
  // each contact starts at its own fine step and the log matches the one with every step.
  std::uint64_t with_jumps = 0, without = 0;
  const auto jumped = free_stream(64, true, &with_jumps);
  const auto stepped = free_stream(64, false, &without);
  REQUIRE(jumped.size() == stepped.size());
  for (const auto& [id, f] : stepped) {
    const auto& m = jumped.at(id);
    CHECK(m.time == doctest::Approx(f.time).epsilon(1e-12).scale(0));
    CHECK((m.point - f.point).norm() <= 1e-12);
    CHECK((m.rebound_velocity - f.rebound_velocity).norm() <= 1e-9 * f.impact_speed);
  }
  CHECK(with_jumps < without / 2);
}

TEST_CASE("ballistic jumps stop before a touch inside a macro step, and skip a near miss") {
  // Two shots closing at 200 m/s from 2.2 mm: they touch 8.1 us in, inside the third macro
  // step of 64 fine steps (4 us each); a second pair passes 0.3 mm clear of touching.
  const auto run = [](int substeps, bool jumps) {
    ShotList<double> list({shot_at(V3(-1.1e-3, 0, 5e-3), V3(100, 0, 0)),
                           shot_at(V3(1.1e-3, 2e-5, 5e-3), V3(-100, 0, 0)),
                           shot_at(V3(-1.1e-3, 6e-3, 5e-3), V3(100, 0, 0)),
                           shot_at(V3(1.1e-3, 6e-3 + 2 * shot_radius + 3e-4, 5e-3), V3(-100, 0, 0))});
    auto s = nozzle_settings(4, substeps);
    s.multi_rate.ballistic_jumps = jumps;
    Simulation sim(s, HertzMindlinExact{}, FixedRestitution<double>(0.4), AllPairs{},
                   std::move(list), CollisionCounter{});
    sim.run({.simulated_time = 30e-6});
    REQUIRE(sim.observer<CollisionCounter>().shot_shot == 1);
    return std::pair(velocities_by_id(sim), sim.fine_particle_steps());
  };
  const auto [fixed, fixed_steps] = run(0, false);
  const auto [stepped, stepped_steps] = run(64, false);
  const auto [jumped, jumped_steps] = run(64, true);
  REQUIRE(fixed.size() == 4);
  CHECK(fixed.at(0).x() < 0);  // the first pair rebounded
  check_same_velocities(jumped, fixed);
  check_same_velocities(stepped, fixed);
  CHECK(fixed.at(2) == V3(100, 0, 0));  // the near miss flew on untouched
  CHECK(jumped_steps < stepped_steps);
}

TEST_CASE("a ballistic jump flies over resolved contacts: their samples, every step's outcome") {
  // Two shots land on the plate 1.5 mm apart, 2 us after each other, and a third skims the
  // plate past the first one's contact, 0.3 mm clear of it, too far to crowd it (a shot
  // that could reach it within its duration would have it sampled by the step instead).
  // With jumps the shots on resolved trajectories take their samples k at a time, so the
  // contacts cost no fine steps; the impacts and every velocity are those of every step.
  const auto run = [](int substeps, bool jumps) {
    const double z0 = shot_radius + 1e-3;  // each touches after 10 us at 100 m/s
    ShotList<double> list({shot_at(V3(0, 0, z0), V3(0, 0, -100)),
                           shot_at(V3(1.5e-3, 0, z0 + 2e-4), V3(0, 0, -100)),
                           shot_at(V3(-1e-4, 2 * shot_radius + 3e-4, shot_radius + 2e-5),
                                   V3(10, 0, 0))});
    auto s = nozzle_settings(3, substeps);
    s.multi_rate.ballistic_jumps = jumps;
    s.shot_target_friction = 0.3;
    Simulation sim(s, HertzMindlinExact{}, FixedRestitution<double>(0.4), AllPairs{},
                   std::move(list), CollisionCounter{}, ImpactLog<double>{});
    sim.run({.simulated_time = 20e-6});
    REQUIRE(sim.observer<CollisionCounter>().shot_target == 2);
    REQUIRE(sim.observer<CollisionCounter>().shot_shot == 0);
    REQUIRE(sim.resolved_target_impacts() == 2);
    return std::tuple(velocities_by_id(sim), sim.fine_particle_steps(),
                      sim.observer<ImpactLog<double>>().records());
  };
  const auto [fixed, fixed_steps, fixed_log] = run(0, false);
  const auto [stepped, stepped_steps, stepped_log] = run(64, false);
  const auto [jumped, jumped_steps, jumped_log] = run(64, true);
  check_same_velocities(stepped, fixed);
  check_same_velocities(jumped, fixed);
  REQUIRE(jumped_log.size() == 2);
  REQUIRE(fixed_log.size() == 2);
  for (std::size_t k = 0; k < 2; ++k) {
    CHECK(jumped_log[k].shot_id == fixed_log[k].shot_id);
    CHECK(jumped_log[k].time == doctest::Approx(fixed_log[k].time).epsilon(1e-12).scale(0));
    CHECK((jumped_log[k].rebound_velocity - fixed_log[k].rebound_velocity).norm() <= 1e-9 * 100);
  }
  CHECK(fixed.at(0).z() > 0);  // both rebounded
  CHECK(fixed.at(1).z() > 0);
  CHECK(fixed.at(2) == V3(10, 0, 0));  // the third flew past untouched
  // Fine particle-steps (3 shots active): 896 without jumps. With them, 72: the steps at each
  // touch and release and where no jump fits. Each contact spans ~15 fine steps, 45 of the 3
  // shots; jumps that stopped at an open contact (before the twenty-seventh session) took 156.
  CHECK(stepped_steps > 600);
  CHECK(jumped_steps < 110);
}

TEST_CASE("a jump over a resolved contact stops at its release: a shot met soon after") {
  // An oblique shot lands on the plate and rebounds towards a resting one, which it strikes
  // ~6 us after leaving the plate; at the touch the resting one is too far to crowd the contact
  // (it is resolved). Macro steps of 256 fine steps (16 us): a jump that ran on past the
  // release would carry the rebounding shot through the resting one.
  const auto run = [](int substeps, bool jumps) {
    const double a = shot_radius;
    ShotList<double> list({shot_at(V3(1e-3, 0, a + 1e-3 * std::sqrt(3.0)), V3(-50, 0, -86.6)),
                           shot_at(V3(-0.634e-3, 0, a + 0.608e-3), V3::Zero())});
    auto s = nozzle_settings(2, substeps);
    s.multi_rate.ballistic_jumps = jumps;
    s.shot_target_friction = 0.3;
    Simulation sim(s, HertzMindlinExact{}, FixedRestitution<double>(0.4), AllPairs{},
                   std::move(list), CollisionCounter{});
    sim.run({.simulated_time = 40e-6});
    REQUIRE(sim.observer<CollisionCounter>().shot_target == 1);
    REQUIRE(sim.resolved_target_impacts() == 1);
    REQUIRE(sim.observer<CollisionCounter>().shot_shot == 1);
    return velocities_by_id(sim);
  };
  const auto fixed = run(0, false), jumped = run(256, true);
  check_same_velocities(jumped, fixed);
  CHECK(fixed.at(1).x() < -20);  // struck up and away from the plate
  CHECK(fixed.at(1).z() > 20);
}

TEST_CASE("a jump ends early enough for every landing to be resolved, at any phase of a step") {
  // A shot falls straight onto the plate (the tangent bound of its touch is then exact) with
  // no gap margin, from heights spread over one fine step's flight: every jump must end a
  // step or more before the touch, so that the step before it finds the touch ahead and
  // resolves the contact, as with every step taken.
  const double dt = 0.2 * rayleigh, speed = 100;
  for (int phase = 0; phase < 16; ++phase) {
    CAPTURE(phase);
    const double z0 = shot_radius + 1e-3 + speed * dt * phase / 16.0;
    const auto run = [&](int substeps) {
      ShotList<double> list({shot_at(V3(0, 0, z0), V3(0, 0, -speed))});
      auto s = nozzle_settings(1, substeps);
      s.multi_rate.gap_margin_fraction_of_radius = 0;
      Simulation sim(s, HertzMindlinExact{}, FixedRestitution<double>(0.4), AllPairs{},
                     std::move(list), ImpactLog<double>{});
      sim.run({.simulated_time = 15e-6});
      REQUIRE(sim.observer<ImpactLog<double>>().records().size() == 1);
      CHECK(sim.resolved_target_impacts() == 1);
      return sim.observer<ImpactLog<double>>().records()[0];
    };
    const auto fixed = run(0), jumped = run(64);
    CHECK(jumped.time == doctest::Approx(fixed.time).epsilon(1e-12).scale(0));
    CHECK((jumped.rebound_velocity - fixed.rebound_velocity).norm() <= 1e-9 * speed);
  }
}

TEST_CASE("shots emitted during a jump enter at its end, where their free flight puts them") {
  // Eight shots emitted 1.1 us apart, 1 mm beside each other, fly down from 15 mm: nothing
  // can touch in 20 us, so every macro step is one jump and the emissions within it cost no
  // fine step (jumps that stopped two fine steps before each emission took 35 particle-steps).
  const auto run = [](int substeps) {
    std::vector<ScheduledShot<double>> shots;
    for (int k = 0; k < 8; ++k)
      shots.push_back(shot_at(V3(1e-3 * k, 0, 15e-3), V3(0, 0, -100), 0.5e-6 + 1.1e-6 * k));
    const auto settings = nozzle_settings(shots.size(), substeps);
    Simulation sim(settings, HertzMindlinExact{}, FixedRestitution<double>(0.4), AllPairs{},
                   ShotList<double>(std::move(shots)), CollisionCounter{});
    sim.run({.simulated_time = 20e-6});
    return std::pair(positions_by_id(sim), sim.fine_particle_steps());
  };
  const auto [fixed, fixed_steps] = run(0);
  const auto [jumped, jumped_steps] = run(64);
  REQUIRE(fixed.size() == 8);
  REQUIRE(jumped.size() == 8);
  for (const auto& entry : fixed) {
    const std::uint64_t id = entry.first;
    CAPTURE(id);
    CHECK((jumped.at(id) - entry.second).norm() <= 1e-12);
  }
  CHECK(fixed_steps > 1000);
  CHECK(jumped_steps == 0);
}

TEST_CASE("a shot emitted into the path of another collides as with fixed stepping") {
  // A shot rises at 50 m/s towards the emission point of a second one, emitted at 10 us at
  // 100 m/s down: they touch 0.2 us (3 fine steps) after the emission, in a macro step of 64.
  // A jump over the emission that left out the emitted shot's path would carry the first one
  // through the place where the second enters.
  const auto run = [](int substeps) {
    const double emitted_at = 10e-6, z_emit = 10e-3, closing = 150 * 0.2e-6;
    const double z_rising = z_emit - 2 * shot_radius - closing - 50 * emitted_at;
    ShotList<double> list({shot_at(V3(0, 1e-5, z_rising), V3(0, 0, 50)),
                           shot_at(V3(0, 0, z_emit), V3(0, 0, -100), emitted_at)});
    Simulation sim(nozzle_settings(2, substeps), HertzMindlinExact{},
                   FixedRestitution<double>(0.4), AllPairs{}, std::move(list),
                   CollisionCounter{});
    sim.run({.simulated_time = 20e-6});
    REQUIRE(sim.observer<CollisionCounter>().shot_shot == 1);
    CHECK(sim.deferred_emissions() == 0);
    return velocities_by_id(sim);
  };
  const auto fixed = run(0), jumped = run(64);
  REQUIRE(fixed.size() == 2);
  CHECK(fixed.at(0).z() < 0);  // the rising shot was struck back down
  check_same_velocities(jumped, fixed);
}

TEST_CASE("a shot emitted just above the target lands as with fixed stepping") {
  // Emitted at 5 us, 50 um above the plate at 100 m/s: it touches 0.5 us (8 fine steps) later,
  // inside a macro step of 64. A jump over the emission that left out its path to the target
  // would put it into the plate.
  const auto run = [](int substeps) {
    ShotList<double> list({shot_at(V3(0, 0, shot_radius + 5e-5), V3(0, 0, -100), 5e-6)});
    Simulation sim(nozzle_settings(1, substeps), HertzMindlinExact{},
                   FixedRestitution<double>(0.4), AllPairs{}, std::move(list),
                   ImpactLog<double>{});
    sim.run({.simulated_time = 10e-6});
    const auto& log = sim.observer<ImpactLog<double>>().records();
    REQUIRE(log.size() == 1);
    return log[0];
  };
  const auto fixed = run(0), jumped = run(64);
  CHECK(fixed.time == doctest::Approx(5.5e-6).epsilon(1e-9));
  CHECK(jumped.time == doctest::Approx(fixed.time).epsilon(1e-12).scale(0));
  CHECK((jumped.rebound_velocity - fixed.rebound_velocity).norm() <= 1e-9 * 100);
  CHECK(jumped.rebound_velocity.z() == doctest::Approx(40).epsilon(1e-4));  // CoR 0.4
}

namespace {

/// A shot at 100 m/s runs into a resting one 3 mm away, far above the target (one macro step
/// of 64 fine steps is 0.4 mm of its flight), with `others` in the scene besides: the one
/// shot-shot collision in 60 us, every shot's velocity then, and the shots active at the end.
struct CollisionAhead {
  std::map<std::uint64_t, V3> velocity;
  std::size_t active;
};
CollisionAhead collision_ahead(int substeps,
                               const std::vector<ScheduledShot<double>>& others = {}) {
  std::vector<ScheduledShot<double>> shots{shot_at(V3(0, 0, 5e-3), V3(100, 0, 0)),
                                           shot_at(V3(3e-3, 1e-4, 5e-3), V3::Zero())};
  shots.insert(shots.end(), others.begin(), others.end());
  auto s = nozzle_settings(shots.size(), substeps);
  Simulation sim(s, HertzMindlinExact{}, FixedRestitution<double>(0.4), AllPairs{},
                 ShotList<double>(std::move(shots)), CollisionCounter{});
  sim.run({.simulated_time = 60e-6});
  REQUIRE(sim.observer<CollisionCounter>().shot_shot == 1);
  return {velocities_by_id(sim), sim.particles().size()};
}

}  // namespace

TEST_CASE("a collision many macro steps ahead has the outcome of fixed stepping") {
  const auto fixed = collision_ahead(0).velocity, multi = collision_ahead(64).velocity;
  REQUIRE(fixed.size() == 2);
  CHECK(fixed.at(1).x() > 10);  // the resting shot was struck
  check_same_velocities(multi, fixed);
}

TEST_CASE("with many shots active a collision far ahead still has the outcome of fixed steps") {
  // The collision of the test above, with 36 shots resting 1 um above the target (each active
  // by its gap at every macro step): more than certificate_active_limit shots are active, so
  // the scene's sweep of all pairs classifies them, not the free shots' certificates.
  std::vector<ScheduledShot<double>> resting;
  for (int k = 0; k < 36; ++k)
    resting.push_back(shot_at(V3(-6e-3 + 2e-3 * (k % 6), -6e-3 + 2e-3 * (k / 6),
                                 shot_radius + 1e-6),
                              V3::Zero()));
  const auto fixed = collision_ahead(0, resting).velocity;
  const CollisionAhead multi_run = collision_ahead(64, resting);
  CHECK(multi_run.active >= 36);  // the resting shots are active
  const auto& multi = multi_run.velocity;
  REQUIRE(fixed.size() == 38);
  CHECK(fixed.at(1).x() > 10);  // the resting shot was struck
  check_same_velocities(multi, fixed);
}

TEST_CASE("shots freed while many were active still find their collision many steps ahead") {
  // 36 shots rise from 1 um above the target at 50 m/s: more than certificate_active_limit are
  // active in the first macro steps (the sweep classifies them), then all fly free. Two of
  // them converge and collide ~3 mm up, many macro steps after they turned free.
  const auto run = [](int substeps) {
    std::vector<ScheduledShot<double>> shots{
        shot_at(V3(-1e-3, 0, shot_radius + 1e-6), V3(50.0 / 3, 0, 50)),
        shot_at(V3(1e-3, 1e-4, shot_radius + 1e-6), V3(-50.0 / 3, 0, 50))};
    for (int k = 0; k < 34; ++k)
      shots.push_back(shot_at(V3(-12e-3 + 2e-3 * (k % 12) + 1e-3 * (k / 12 % 2),
                                 4e-3 + 2e-3 * (k / 12), shot_radius + 1e-6),
                              V3(0, 0, 50)));
    auto s = nozzle_settings(shots.size(), substeps);
    Simulation sim(s, HertzMindlinExact{}, FixedRestitution<double>(0.4), AllPairs{},
                   ShotList<double>(std::move(shots)), CollisionCounter{});
    sim.step();
    if (substeps > 0) CHECK(sim.particles().size() == 36);  // all active at first
    sim.run({.simulated_time = 100e-6});
    if (substeps > 0) CHECK(sim.particles().size() < 4);  // then (nearly) all free
    REQUIRE(sim.observer<CollisionCounter>().shot_shot == 1);
    REQUIRE(sim.observer<CollisionCounter>().shot_target == 0);
    return velocities_by_id(sim);
  };
  const auto fixed = run(0), multi = run(64);
  REQUIRE(fixed.size() == 36);
  CHECK(fixed.at(0).x() < 10);  // the converging pair collided
  check_same_velocities(multi, fixed);
}

TEST_CASE("a row struck within one macro step passes the blow on as with fixed stepping") {
  // A shot at 100 m/s strikes the first of five resting in a row along x, 20 um apart, far
  // above the target: the blow runs down the row within a macro step or two (a Newton's
  // cradle). Only the first pair is closing; each further shot is active because the one
  // before it may be struck and reach it within the macro step, so the chain must be followed
  // from every shot it marks, down to the last.
  const auto run = [](int substeps) {
    const double pitch = 2 * shot_radius + 20e-6;
    std::vector<ScheduledShot<double>> shots{shot_at(V3(-pitch - 0.1e-3, 0, 5e-3), V3(100, 0, 0))};
    for (int k = 0; k < 5; ++k) shots.push_back(shot_at(V3(pitch * k, 0, 5e-3), V3::Zero()));
    auto s = nozzle_settings(shots.size(), substeps);
    Simulation sim(s, HertzMindlinExact{}, FixedRestitution<double>(0.4), AllPairs{},
                   ShotList<double>(std::move(shots)), CollisionCounter{});
    sim.run({.simulated_time = 20e-6});
    REQUIRE(sim.observer<CollisionCounter>().shot_shot >= 5);
    return velocities_by_id(sim);
  };
  const auto fixed = run(0);
  REQUIRE(fixed.size() == 6);
  CHECK(fixed.at(5).x() > 10);  // the last of the row was struck
  for (const int substeps : {32, 64}) {
    CAPTURE(substeps);
    check_same_velocities(run(substeps), fixed);
  }
}

TEST_CASE("pairs closing head-on from every phase collide as with fixed stepping") {
  // Ten pairs on one line along x, 5 mm apart, each closing head-on at 200 m/s from its own
  // distance, 1.2 to 1.57 mm: the macro steps start at every phase of their approach, some with
  // the pair nearly a whole search reach apart, where a search a little short loses it (and
  // where a free pair's certificate comes due just in time).
  const auto run = [](int substeps) {
    std::vector<ScheduledShot<double>> shots;
    for (int k = 0; k < 10; ++k) {
      const double centre = -22.5e-3 + 5e-3 * k, half = 0.5 * (1.2e-3 + 0.041e-3 * k);
      shots.push_back(shot_at(V3(centre - half, 0, 5e-3), V3(100, 0, 0)));
      shots.push_back(shot_at(V3(centre + half, 1e-5 * k, 5e-3), V3(-100, 0, 0)));
    }
    auto s = nozzle_settings(shots.size(), substeps);
    Simulation sim(s, HertzMindlinExact{}, FixedRestitution<double>(0.4), AllPairs{},
                   ShotList<double>(std::move(shots)), CollisionCounter{});
    sim.run({.simulated_time = 20e-6});
    REQUIRE(sim.observer<CollisionCounter>().shot_shot == 10);
    return velocities_by_id(sim);
  };
  const auto fixed = run(0);
  REQUIRE(fixed.size() == 20);
  for (std::uint64_t id = 0; id < 20; id += 2) CHECK(fixed.at(id).x() < -10);  // rebounded
  for (const int substeps : {16, 32, 64}) {
    CAPTURE(substeps);
    check_same_velocities(run(substeps), fixed);
  }
}

// The energy ledger under multi-rate stepping: tests/scene/test_simulation.cpp, with fixed
// stepping in the same test case.

TEST_CASE("multi-rate: the same seed gives a byte-identical impact log") {
  const auto run = [](std::uint64_t seed) {
    auto p = paper_nozzle_parameters<double>(100.0, 90.0);
    p.seed = seed;
    auto settings = nozzle_settings(scale_shots, 32);
    settings.shot_target_friction = 0.3;
    Simulation sim(settings, HertzMindlinExact{}, ImpactCountTable<double>{},
                   HashedCellList<double>(0.1 * shot_radius), CircularNozzle<double>(p),
                   ImpactLog<double>{}, CollisionCounter{});
    sim.run({});
    std::ostringstream out;
    sim.observer<ImpactLog<double>>().write_csv(out);
    out << sim.observer<CollisionCounter>().shot_shot << '\n';
    return out.str();
  };
  const std::string a = run(5), b = run(5), c = run(6);
  CHECK(a.size() > ImpactLog<double>::csv_header().size() + 100);
  CHECK(a == b);
  CHECK(a != c);
}

TEST_CASE("a shot emitted into the place of another waits there until it is clear") {
  for (int substeps : {0, 16}) {
    CAPTURE(substeps);
    // The first shot drifts away at 1 m/s; the second is emitted 1 us later at the same place.
    const V3 at(0, 0, 5e-3);
    ShotList<double> list({shot_at(at, V3(1, 0, 0)), shot_at(at, V3(0, 0, -100), 1e-6)});
    auto s = nozzle_settings(2, substeps);
    Simulation sim(s, HertzMindlinExact{}, FixedRestitution<double>(0.4), AllPairs{},
                   std::move(list), CollisionCounter{}, ImpactLog<double>{});
    sim.run({.simulated_time = 1e-3});
    CHECK(sim.deferred_emissions() > 0);
    CHECK(sim.observer<CollisionCounter>().shot_shot == 0);
    const auto& log = sim.observer<ImpactLog<double>>().records();
    REQUIRE(log.size() == 1);
    CHECK(log[0].shot_id == 1);
    CHECK(log[0].velocity == V3(0, 0, -100));
    // It entered once the first had moved a diameter away: 2 r / (1 m/s) after t = 0.
    const double entered = log[0].time - (5e-3 - shot_radius) / 100;
    CHECK(entered == doctest::Approx(2 * shot_radius / 1.0).epsilon(2e-3).scale(0));
  }
}

TEST_CASE("a macro step that begins inside a collision lets the struck shot outrun both") {
  // A shot at 100 m/s strikes a resting one head-on, far from the target, in macro steps of
  // 32 fine steps, from gaps spread over one macro step's flight: some macro steps begin with
  // both below 76 m/s, and the struck one leaves at 95 (shot-shot CoR 0.9), above 1.25 times
  // either (a cap from the speeds at the macro step's start alone stopped such runs). The cap
  // counts what the contact began with, so each run goes on, with fixed stepping's velocities.
  const double macro_flight = 100 * 32 * 0.2 * rayleigh;
  for (int phase = 0; phase < 16; ++phase) {
    CAPTURE(phase);
    const double gap = 1e-4 + macro_flight * phase / 16.0;
    const auto run = [gap](int substeps) {
      ShotList<double> list({shot_at(V3(0, 0, 10e-3), V3(100, 0, 0)),
                             shot_at(V3(2 * shot_radius + gap, 0, 10e-3), V3::Zero())});
      auto s = nozzle_settings(2, substeps);
      s.shot_shot_restitution = 0.9;
      Simulation sim(s, HertzMindlinExact{}, FixedRestitution<double>(0.4), AllPairs{},
                     std::move(list), CollisionCounter{});
      sim.run({.simulated_time = 10e-6});
      REQUIRE(sim.observer<CollisionCounter>().shot_shot == 1);
      return velocities_by_id(sim);
    };
    const auto fixed = run(0), multi = run(32);
    REQUIRE(fixed.size() == 2);
    CHECK(fixed.at(1).x() == doctest::Approx(95).epsilon(1e-2));  // 100 (1 + 0.9) / 2, sampled
    check_same_velocities(multi, fixed);
  }
}

TEST_CASE("a shot struck above the speed cap stops the run with a diagnostic") {
  // A paper shot at 100 m/s hits one of half its radius (an eighth of its mass) at rest: that
  // one leaves at about (1 + e) 100 / (1 + 1/8) = 133 m/s, above 1.25 x the fastest shot.
  const auto run = [](double speed_margin) {
    ShotList<double> list({shot_at(V3(0, 0, 5e-3), V3(100, 0, 0)),
                           shot_at(V3(2e-3, 0, 5e-3), V3::Zero(), 0, shot_radius / 2)});
    auto s = nozzle_settings(2, 32);
    s.multi_rate.speed_margin = speed_margin;
    Simulation sim(s, HertzExact{}, FixedRestitution<double>(0.4), AllPairs{}, std::move(list),
                   CollisionCounter{});
    sim.run({.simulated_time = 60e-6});
    return sim.observer<CollisionCounter>().shot_shot;
  };
  CHECK_THROWS_WITH_AS(run(1.25), doctest::Contains("speed_margin"), simulation_error);
  CHECK_THROWS_WITH_AS(run(1.25), doctest::Contains("shot 1"), simulation_error);
  CHECK(run(2.0) == 1);
}

TEST_CASE("multi_rate settings out of range name the field") {
  const auto make = [](auto change) {
    auto s = nozzle_settings(1, 16);
    change(s.multi_rate);
    return Simulation(s, HertzExact{}, FixedRestitution<double>(0.4), NoPairs{},
                      ShotList<double>({}));
  };
  using peendem_test::parameter_of;
  CHECK(parameter_of([&] { make([](auto& m) { m.substeps = 1; }); }) == "multi_rate.substeps");
  CHECK(parameter_of([&] { make([](auto& m) { m.substeps = -4; }); }) == "multi_rate.substeps");
  CHECK(parameter_of([&] { make([](auto& m) { m.speed_margin = 0.9; }); }) ==
        "multi_rate.speed_margin");
  CHECK(parameter_of([&] { make([](auto& m) { m.gap_margin_fraction_of_radius = -1; }); }) ==
        "multi_rate.gap_margin_fraction_of_radius");
  CHECK_NOTHROW(make([](auto& m) { m.substeps = 0; }));
}
