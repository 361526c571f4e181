// Tests of scene/simulation.hpp: single impacts against closed forms, exact impact velocities
// of a free stream, the kinetic-energy ledger, reproducibility, and the static cost of left-out
// policies.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "peendem/contact/contact_law.hpp"
#include "peendem/core/time_step.hpp"
#include "peendem/emit/circular_nozzle.hpp"
#include "peendem/emit/shot_list.hpp"
#include "peendem/observe/impact_log.hpp"
#include "peendem/observe/statistics.hpp"
#include "peendem/restitution/fixed.hpp"
#include "peendem/restitution/impact_count_table.hpp"
#include "peendem/scene/simulation.hpp"
#include "peendem/spatial/cell_list.hpp"
#include "peendem/spatial/no_pairs.hpp"
#include "support/box_mesh.hpp"
#include "support/scene_shots.hpp"

using namespace peendem;
using V3 = Eigen::Vector3d;

namespace {

#ifdef PEENDEM_SANITIZE
constexpr std::size_t scale_shots = 8;
#else
constexpr std::size_t scale_shots = 100;
#endif

using peendem_test::AllPairs;
using peendem_test::shot_at;
using peendem_test::shot_mass;
using peendem_test::shot_radius;

/// Passes an emitter through and keeps what it emitted.
template <class E>
struct RecordingEmitter {
  using scalar_type = typename E::scalar_type;
  E inner;
  std::vector<ParticleInit<double>> emitted;
  template <class Sink>
  void emit_until(double t, Sink&& sink) {
    inner.emit_until(t, [&](const ParticleInit<double>& p, double te) {
      emitted.push_back(p);
      sink(p, te);
    });
  }
  [[nodiscard]] std::size_t shots_emitted() const { return inner.shots_emitted(); }
};

PairProperties<double> steel_on_steel_wall() {
  return sphere_wall(Material<double>::steel(), shot_radius, shot_mass, Material<double>::steel());
}

SceneSettings<double> single_shot_settings(double dt) {
  SceneSettings<double> s;
  s.time_step = dt;
  s.domain_lower = V3(-1e-2, -1e-2, -1e-3);
  s.domain_upper = V3(1e-2, 1e-2, shot_radius + 2e-5);
  s.shot_limit = 1;
  return s;
}

/// The paper's cube as the target (top face at z = 0), in a 2 m domain.
SceneSettings<double> cube_settings(double dt) {
  SceneSettings<double> s = single_shot_settings(dt);
  s.target = Box<double>(V3(-15e-3, -15e-3, -30e-3), V3(15e-3, 15e-3, 0));
  s.domain_lower = V3(-1, -1, -1);
  s.domain_upper = V3(1, 1, 1);
  return s;
}

/// The paper's nozzle at 20 % of the Rayleigh step, with a domain box around jet and face.
SceneSettings<double> nozzle_settings(std::size_t shots) {
  SceneSettings<double> s;
  s.time_step = 0.2 * rayleigh_time_step(shot_radius, Material<double>::steel());
  s.target = Rectangle<double>(V3::Zero(), V3::UnitZ(), V3::UnitX(), 15e-3, 15e-3);
  s.domain_lower = V3(-30e-3, -30e-3, -1e-3);
  s.domain_upper = V3(30e-3, 30e-3, 21e-3);
  s.shot_limit = shots;
  return s;
}

}  // namespace

TEST_CASE("one normal impact on the face: the prescribed CoR and the emitted speed in the log") {
  const double v = 100, e = 0.4;
  const auto pair = steel_on_steel_wall();
  const double t_c = hertz_contact_duration(pair, v);
  const double dt = t_c / 1000;  // fine: the continuous-time damping map applies
  ShotList<double> list({shot_at(V3(0, 0, shot_radius + 2e-6), V3(0, 0, -v))});
  Simulation sim(single_shot_settings(dt), HertzExact{}, FixedRestitution<double>(e), NoPairs{},
                 std::move(list), ImpactLog<double>{}, CollisionCounter{});
  const auto reason = sim.run({});
  CHECK(reason == StopReason::drained);
  const auto& log = sim.observer<ImpactLog<double>>();
  REQUIRE(log.size() == 1);
  const auto& r = log.records()[0];
  CHECK(sim.observer<CollisionCounter>().shot_target == 1);
  CHECK(sim.observer<CollisionCounter>().shot_shot == 0);
  // Nothing acts before the touch: the logged impact velocity is the emitted one, exactly.
  CHECK(r.velocity == V3(0, 0, -v));
  CHECK(r.impact_speed == v);
  CHECK(r.normal_speed == v);
  CHECK(r.tangential_speed == 0);
  CHECK(r.impact_angle == 90);
  CHECK(r.normal_restitution == e);
  CHECK(r.spot_count == 0);
  CHECK(r.point == V3(0, 0, 0));
  // Delivered CoR: rebound over incoming normal speed (the map is exact as dt -> 0).
  CHECK(r.rebound_velocity.z() / v == doctest::Approx(e).epsilon(3e-3).scale(0));
  // Booked loss = kinetic energy in minus out, computed from the velocities.
  const double loss = 0.5 * shot_mass * (v * v - r.rebound_velocity.squaredNorm());
  CHECK(r.energy_loss == doctest::Approx(loss).epsilon(1e-9).scale(0));
  CHECK(r.energy_loss == doctest::Approx(0.5 * shot_mass * v * v * (1 - e * e)).epsilon(6e-3).scale(0));
  // Damping lengthens the contact beyond the elastic t_c (with tension allowed, by ~13 % at 0.4).
  CHECK(r.duration > t_c);
  CHECK(r.duration < 1.25 * t_c);
}

TEST_CASE("an elastic impact on the face matches Hertz: peak force and duration") {
  const double v = 75;
  const auto pair = steel_on_steel_wall();
  const auto hertz = hertz_impact(pair, v);
  const double dt = hertz.contact_duration / 2000;
  ShotList<double> list({shot_at(V3(1e-3, -2e-3, shot_radius + 1e-6), V3(0, 0, -v))});
  Simulation sim(single_shot_settings(dt), HertzElastic{}, FixedRestitution<double>(1.0), NoPairs{},
                 std::move(list), ImpactLog<double>{});
  sim.run({});
  const auto& log = sim.observer<ImpactLog<double>>();
  REQUIRE(log.size() == 1);
  const auto& r = log.records()[0];
  CHECK(r.point == V3(1e-3, -2e-3, 0));
  CHECK(r.peak_normal_force == doctest::Approx(hertz.peak_force).epsilon(1e-4).scale(0));
  CHECK(std::abs(r.duration - hertz.contact_duration) <= 2 * dt);
  CHECK(r.rebound_velocity.z() == doctest::Approx(v).epsilon(1e-6).scale(0));
}

TEST_CASE("a Box target: a shot on a side face rebounds along that face's normal") {
  const double v = 50, e = 0.6;
  // The shot flies in -x onto the cube's +x side face.
  auto settings = cube_settings(hertz_contact_duration(steel_on_steel_wall(), v) / 1000);
  settings.domain_upper.x() = 15e-3 + shot_radius + 2e-5;
  const V3 start(15e-3 + shot_radius + 1e-6, 2e-3, -10e-3);
  ShotList<double> list({shot_at(start, V3(-v, 0, 0))});
  Simulation sim(settings, HertzExact{}, FixedRestitution<double>(e), NoPairs{}, std::move(list),
                 ImpactLog<double>{});
  sim.run({});
  const auto& log = sim.observer<ImpactLog<double>>().records();
  REQUIRE(log.size() == 1);
  CHECK(log[0].point == V3(15e-3, 2e-3, -10e-3));
  CHECK(log[0].normal_speed == v);
  CHECK(log[0].tangential_speed == 0);
  CHECK(log[0].rebound_velocity.x() / v == doctest::Approx(e).epsilon(3e-3).scale(0));
  CHECK(std::abs(log[0].rebound_velocity.z()) <= 1e-12 * v);
}

TEST_CASE("a Box target: shots on all five open faces at once, far shots between them") {
  // More shots than a batch has lanes, so the near-wall pass runs as batches and a tail: each
  // face's shot sits at a different lane, with shots far from the cube around it.
  const double v = 50, e = 0.6;
  auto settings = cube_settings(hertz_contact_duration(steel_on_steel_wall(), v) / 200);
  const double off = shot_radius + 1e-6;
  const std::vector<std::pair<V3, V3>> faces = {  // start, unit velocity
      {V3(15e-3 + off, 2e-3, -10e-3), V3(-1, 0, 0)}, {V3(-15e-3 - off, -3e-3, -5e-3), V3(1, 0, 0)},
      {V3(4e-3, 15e-3 + off, -20e-3), V3(0, -1, 0)}, {V3(-1e-3, -15e-3 - off, -8e-3), V3(0, 1, 0)},
      {V3(5e-3, -6e-3, off), V3(0, 0, -1)}};
  std::vector<ScheduledShot<double>> shots;
  for (std::size_t k = 0; k < 17; ++k) {
    if (k % 3 == 1 && k / 3 < faces.size()) {
      shots.push_back(shot_at(faces[k / 3].first, v * faces[k / 3].second));
    } else {  // far above the top face, flying away from it
      shots.push_back(shot_at(V3(-12e-3 + 1.5e-3 * double(k), 0, 40e-3), V3(0, 0, 1)));
    }
  }
  settings.shot_limit = shots.size();
  Simulation sim(settings, HertzExact{}, FixedRestitution<double>(e), NoPairs{},
                 ShotList<double>(std::move(shots)), ImpactLog<double>{});
  sim.run({.steps = 4000});
  const auto& log = sim.observer<ImpactLog<double>>().records();
  REQUIRE(log.size() == faces.size());
  for (const auto& face : faces) {
    const V3 dir = face.second, point = face.first + off * dir;
    const auto hit = std::find_if(log.begin(), log.end(),
                                  [&](const auto& r) { return (r.point - point).norm() < 1e-9; });
    REQUIRE(hit != log.end());
    CHECK(hit->normal_speed == doctest::Approx(v).epsilon(1e-12).scale(0));
    CHECK(-hit->rebound_velocity.dot(dir) / v == doctest::Approx(e).epsilon(3e-3).scale(0));
  }
}

TEST_CASE("two shots head-on: one collision, the shot-shot CoR, momentum conserved") {
  const double v = 10, e = 0.5;
  const auto& steel = Material<double>::steel();
  const auto pair = sphere_sphere(steel, shot_radius, shot_mass, steel, shot_radius, shot_mass);
  const double dt = hertz_contact_duration(pair, 2 * v) / 1000;
  const double z = 5e-3;  // far above the face
  ShotList<double> list({shot_at(V3(-shot_radius - 1e-6, 0, z), V3(v, 0, 0)),
                         shot_at(V3(shot_radius + 1e-6, 0, z), V3(-v, 0, 0))});
  auto settings = single_shot_settings(dt);
  settings.domain_upper.z() = 1e-2;
  settings.domain_lower.x() = -shot_radius - 2e-5;
  settings.domain_upper.x() = shot_radius + 2e-5;
  settings.shot_limit = 2;
  settings.shot_shot_restitution = e;
  struct Collisions {
    std::vector<ShotCollision<double>> list;
    void on_shot_collision(const ShotCollision<double>& c) { list.push_back(c); }
  };
  Simulation sim(settings, HertzExact{}, FixedRestitution<double>(0.4), AllPairs{}, std::move(list),
                 Collisions{}, CollisionCounter{});
  V3 momentum_after = V3::Constant(1);
  double speed_after = 0;
  sim.run({}, [&](const auto& s) {
    if (s.template observer<CollisionCounter>().shot_shot == 1 && s.particles().size() == 2 &&
        speed_after == 0) {
      const auto& p = s.particles();
      momentum_after = shot_mass * V3(p.velocity[0] + p.velocity[1]);
      speed_after = (p.velocity[1] - p.velocity[0]).norm();
    }
  });
  const auto& c = sim.observer<Collisions>().list;
  REQUIRE(c.size() == 1);
  CHECK(sim.observer<CollisionCounter>().shot_target == 0);
  CHECK(c[0].normal_speed == 2 * v);
  CHECK(speed_after / (2 * v) == doctest::Approx(e).epsilon(3e-3).scale(0));
  CHECK(momentum_after.norm() <= 1e-12 * shot_mass * v);
  const double m_star = shot_mass / 2;
  CHECK(c[0].energy_loss ==
        doctest::Approx(0.5 * m_star * (4 * v * v - speed_after * speed_after)).epsilon(1e-9).scale(0));
}

TEST_CASE("a stream without shot-shot contacts hits the face at exactly the emitted velocity") {
  auto p = paper_nozzle_parameters<double>(100.0, 60.0);
  p.seed = 3;
  RecordingEmitter<CircularNozzle<double>> emitter{CircularNozzle<double>(p), {}};
  Simulation sim(nozzle_settings(scale_shots), HertzExact{}, FixedRestitution<double>(0.4),
                 NoPairs{}, std::move(emitter), ImpactLog<double>{});
  CHECK(sim.run({}) == StopReason::drained);
  const auto& emitted = sim.emitter().emitted;
  const auto& log = sim.observer<ImpactLog<double>>().records();
  REQUIRE(sim.shots_emitted() == scale_shots);
  REQUIRE(log.size() == scale_shots);  // each shot hits the face once and leaves
  for (const auto& r : log) {
    REQUIRE(r.shot_id < emitted.size());
    const V3 v0 = emitted[r.shot_id].velocity;
    CHECK(r.velocity == v0);
    CHECK(r.impact_speed == v0.norm());
    CHECK(r.normal_speed == -v0.z());
    CHECK(r.impact_angle == doctest::Approx(60).epsilon(1e-9).scale(0));
  }
}

TEST_CASE("kinetic energy in = out + dissipated, over a scene with all contact kinds") {
  // Fixed stepping, and multi-rate stepping (integrate/multi_rate.hpp: free shots fly macro
  // steps ballistically), which must book the same ledger.
  for (const int substeps : {0, 16}) {
    CAPTURE(substeps);
    auto p = paper_nozzle_parameters<double>(100.0, 75.0);
    p.seed = 11;
    p.inner_diameter = 2.5e-3;  // a narrow jet: repeated impacts at a spot even with few shots
    p.gravity = V3(0, 0, -9.81);
    auto settings = nozzle_settings(scale_shots);
    settings.multi_rate.substeps = substeps;
    settings.gravity = p.gravity;
    settings.shot_target_friction = 0.3;
    settings.shot_shot_friction = 0.3;
    Simulation sim(settings, HertzMindlinExact{}, ImpactCountTable<double>{},
                   HashedCellList<double>(0.1 * shot_radius), CircularNozzle<double>(p),
                   EnergyDissipation<double>{}, CollisionCounter{}, ImpactLog<double>{});
    double worst = 0;
    std::size_t checks = 0;
    sim.run({}, [&](const auto& s) {
      if (substeps == 0 && s.steps() % 97 != 0) return;
      const auto& ledger = s.energy();
      if (ledger.emitted == 0) return;
      worst = std::max(worst, std::abs(s.kinetic_energy() - ledger.expected_kinetic_energy()) /
                                  ledger.emitted);
      ++checks;
    });
    const auto& ledger = sim.energy();
    const auto& lost = sim.observer<EnergyDissipation<double>>();
    const auto& counts = sim.observer<CollisionCounter>();
    CHECK(checks > 10);
    CHECK(worst <= 1e-9);
    CHECK(sim.shots_in_flight() == 0);
    CHECK(sim.shots_emitted() == scale_shots);
    if (scale_shots >= 50) CHECK(counts.shot_shot > 0);  // (the sanitize build's 8 may miss)
    CHECK(ledger.gravity_work != 0);
    // Multi-rate: most shot-steps are free flight, far fewer fine steps than shots x steps.
    if (substeps > 0) CHECK(sim.fine_particle_steps() * 4 < sim.particle_steps());
    CHECK(std::abs(ledger.emitted - ledger.removed + ledger.gravity_work +
                   ledger.shot_target_work + ledger.shot_shot_work) <= 1e-9 * ledger.emitted);
    // All episodes closed: what the observers summed is what the ledger booked.
    CHECK(lost.shot_target == doctest::Approx(-ledger.shot_target_work).epsilon(1e-12).scale(0));
    CHECK(lost.shot_shot == doctest::Approx(-ledger.shot_shot_work).epsilon(1e-12).scale(0));
    CHECK(counts.shot_target >= scale_shots);
    CHECK(lost.shot_target > 0);
    // Emitted energy is N 1/2 m v^2 (no speed spread; gravity adds < 1e-6 over the emission).
    CHECK(ledger.emitted == doctest::Approx(scale_shots * 0.5 * shot_mass * 1e4).epsilon(1e-6).scale(0));
    // Spot counts: later impacts near earlier ones raise the table's CoR.
    const auto& log = sim.observer<ImpactLog<double>>().records();
    std::size_t repeated = 0;
    for (const auto& r : log) {
      CHECK(r.normal_restitution ==
            ImpactCountTable<double>{}.normal({r.impact_speed, r.impact_angle, r.spot_count}));
      // Brute force: earlier impacts within one shot diameter (same-step starts may go either way).
      std::size_t earlier = 0, same_step = 0;
      for (const auto& q : log) {
        if (&q == &r || (q.point - r.point).norm() > 0.58e-3) continue;
        earlier += q.time < r.time;
        same_step += q.time == r.time;
      }
      CHECK(r.spot_count >= earlier);
      CHECK(r.spot_count <= earlier + same_step);
      repeated += r.spot_count > 0;
    }
    CHECK(repeated > 0);
  }
}

namespace {
/// The impact-count table or a fixed CoR, chosen at run time (as the examples choose a model).
struct TableOrFixed {
  static constexpr bool needs_spot_count = true;
  static constexpr bool needs_impact_conditions = false;
  bool table = true;
  [[nodiscard]] double normal(const ImpactInfo<double>& impact) const {
    return table ? ImpactCountTable<double>{}.normal(impact) : 0.4;
  }
  [[nodiscard]] double tangential(const ImpactInfo<double>& impact) const {
    return table ? ImpactCountTable<double>{}.tangential(impact) : 0.4;
  }
  [[nodiscard]] bool reads_spot_count() const { return table; }
};
}  // namespace

TEST_CASE("spots are counted where the model reads the count or the records want it") {
  // Four shots down one spot, 3 mm apart (each contact ends before the next touches).
  std::vector<ScheduledShot<double>> shots;
  for (int k = 0; k < 4; ++k)
    shots.push_back(shot_at(V3(1e-4 * k, 0, shot_radius + 2e-6 + 3e-3 * k), V3(0, 0, -100)));
  for (const bool table : {true, false})
    for (const bool record : {true, false}) {
      CAPTURE(table);
      CAPTURE(record);
      const double dt = 0.2 * rayleigh_time_step(shot_radius, Material<double>::steel());
      auto settings = cube_settings(dt);
      settings.shot_limit = shots.size();
      settings.record_spot_counts = record;
      Simulation sim(settings, HertzExact{}, TableOrFixed{table}, NoPairs{},
                     ShotList<double>(shots), ImpactLog<double>{});
      REQUIRE(sim.run({}) == StopReason::drained);
      auto log = sim.observer<ImpactLog<double>>().records();
      REQUIRE(log.size() == shots.size());
      std::sort(log.begin(), log.end(),
                [](const auto& a, const auto& b) { return a.time < b.time; });
      const bool counted = table || record;
      CHECK(sim.spot_counter().size() == (counted ? shots.size() : 0));
      for (std::size_t k = 0; k < log.size(); ++k) {
        CHECK(log[k].spot_count == (counted ? k : 0));  // all within 0.58 mm of each other
        CHECK(log[k].normal_restitution ==
              (table ? ImpactCountTable<double>{}.normal({100, 90, std::uint32_t(k)}) : 0.4));
      }
    }
}

TEST_CASE("the same seed gives a byte-identical impact log; another seed does not") {
  const auto run = [](std::uint64_t seed) {
    auto p = paper_nozzle_parameters<double>(100.0, 90.0);
    p.seed = seed;
    auto settings = nozzle_settings(scale_shots);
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

TEST_CASE("without gravity only the pushed shots are kicked: the same log as clearing and kicking all") {
  // The scene clears and kicks only the shots a contact pushed while the particle store keeps
  // its shots; asking for mutable particles() makes it clear and kick every shot at the next
  // step, and the pair list measure every shot's move. Asked for every step, the run must
  // give the same log to the byte.
  for (const int substeps : {0, 16}) {
    CAPTURE(substeps);
    const auto run = [&](bool every_shot_every_step) {
      auto p = paper_nozzle_parameters<double>(100.0, 75.0);
      p.seed = 3;
      p.inner_diameter = 2.5e-3;  // a narrow jet: shot-shot contacts too
      auto settings = nozzle_settings(scale_shots);
      settings.multi_rate.substeps = substeps;
      settings.shot_target_friction = 0.3;
      settings.shot_shot_friction = 0.3;
      using Sim = Simulation<double, HertzMindlinExact, FixedRestitution<double>,
                             HashedCellList<double>, CircularNozzle<double>, ImpactLog<double>,
                             CollisionCounter>;
      // The list takes the travel bound in its moving frame (spatial/cell_list.hpp).
      static_assert(Sim::pairs_take_travel && Sim::pairs_take_frame);
      Sim sim(settings, HertzMindlinExact{}, FixedRestitution<double>(0.5),
              HashedCellList<double>(0.1 * shot_radius), CircularNozzle<double>(p),
              ImpactLog<double>{}, CollisionCounter{});
      sim.run({}, [&](const Sim&) {
        if (every_shot_every_step) (void)sim.particles();
      });
      std::ostringstream out;
      sim.observer<ImpactLog<double>>().write_csv(out);
      out << sim.observer<CollisionCounter>().shot_shot << ' '
          << sim.observer<CollisionCounter>().shot_target << '\n';
      // The pair list's rebuilds and repairs: the same with its travel bound (kept while the
      // particle store is left alone) as with a measurement at every step.
      const auto& pairs = sim.pair_source();
      out << pairs.rebuild_count() << ' ' << pairs.repair_count() << '\n';
      return std::pair(out.str(), pairs.measurement_count());
    };
    const auto [sparse, sparse_measurements] = run(false);
    const auto [dense, dense_measurements] = run(true);
    CHECK(sparse.size() > ImpactLog<double>::csv_header().size() + 100);
    CHECK(sparse == dense);
    // With this skin (0.1 R) half of it is ~2 steps' travel at 100 m/s: about every other
    // step is spared (0.45-0.48 measured, in both builds' scene sizes).
    if (substeps == 0) CHECK(5 * sparse_measurements < 3 * dense_measurements);
  }
}

namespace {

/// After every step, checks what shots_to_check() promises for each shot it leaves out,
/// against the state the shot had after the step before (kept by id).
struct QuietShotChecker {
  struct Seen {
    V3 position, velocity, angular_velocity;
  };
  struct Record {
    std::vector<std::pair<ParticleStore<double>::id_type, Seen>> before;  // sorted by id
    std::size_t steps = 0, listed_steps = 0, present = 0, left_out = 0, failures = 0;
    std::string first_failure;
  };
  Record* record;

  template <class Sim>
  void on_step(const Sim& sim) const {
    const auto& p = sim.particles();
    const auto& settings = sim.settings();
    const double dt = settings.time_step;
    const auto* listed = sim.shots_to_check();
    Record& r = *record;
    ++r.steps;
    const auto fail = [&](std::size_t i, const char* what) {
      if (r.failures++ == 0)
        r.first_failure = "step " + std::to_string(sim.steps()) + ", shot " +
                          std::to_string(p.id(i)) + ": " + what;
    };
    if (listed) {
      ++r.listed_steps;
      r.present += p.size();
      std::vector<char> in(p.size(), 0);
      for (std::size_t k = 0; k < listed->size(); ++k) {
        const std::uint32_t i = (*listed)[k];
        if (i >= p.size() || (k > 0 && (*listed)[k - 1] >= i)) fail(0, "list not ascending");
        else in[i] = 1;
      }
      for (std::size_t i = 0; i < p.size(); ++i) {
        if (in[i]) continue;
        ++r.left_out;
        const auto it = std::lower_bound(
            r.before.begin(), r.before.end(), p.id(i),
            [](const auto& e, ParticleStore<double>::id_type id) { return e.first < id; });
        if (it == r.before.end() || it->first != p.id(i)) {
          fail(i, "left out but new");
          continue;
        }
        const Seen& b = it->second;
        const V3 x = p.position[i], v = p.velocity[i];
        if (v != b.velocity) fail(i, "velocity changed");
        if (V3(p.angular_velocity[i]) != b.angular_velocity) fail(i, "angular velocity changed");
        if ((x - (b.position + dt * b.velocity)).cwiseAbs().maxCoeff() > 1e-15)
          fail(i, "moved other than by a drift");
        if (!((x.array() >= settings.domain_lower.array()).all() &&
              (x.array() <= settings.domain_upper.array()).all()))
          fail(i, "outside the domain");
        const double gap = std::visit(
            [&](const auto& wall) {
              if constexpr (requires { wall.gap(x, 1.0); }) return wall.gap(x, p.radius(i));
              else return -wall.contact(x, p.radius(i)).overlap;
            },
            settings.target);
        if (!(gap > 2 * dt * v.norm())) fail(i, "within the contact test's reach of the target");
      }
    }
    r.before.clear();
    for (std::size_t i = 0; i < p.size(); ++i)
      r.before.push_back({p.id(i), {p.position[i], p.velocity[i], p.angular_velocity[i]}});
    std::sort(r.before.begin(), r.before.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
  }
};

}  // namespace

TEST_CASE("quiet shots: a shot shots_to_check() leaves out only drifted, in the domain, clear of the target") {
  // The guards check only the listed shots (observe/stability_guard.hpp). Each shot left out
  // must have kept the velocity and angular velocity it had after the step before, moved by
  // dt times that velocity, and be inside the domain with an exact gap to the target beyond
  // the contact test's reach (2 dt |v|); most steps must have the list. A narrow jet at 75
  // degrees (shot-shot contacts too), on each analytic wall, at a fixed step (multi-rate
  // stepping gives no list), and on the cube as a triangle mesh (its shots listed as for the
  // Box that holds it; the exact gap is then the mesh's own, to its bounding box).
  const V3 lo(-15e-3, -15e-3, -30e-3), hi(15e-3, 15e-3, 0);
  const std::vector<TargetGeometry<double>> targets = {
      Rectangle<double>(V3::Zero(), V3::UnitZ(), V3::UnitX(), 15e-3, 15e-3), Box<double>(lo, hi),
      Plane<double>(V3::Zero(), V3::UnitZ()), MeshTarget<double>(peendem_test::box_mesh(lo, hi))};
  for (std::size_t t = 0; t < targets.size(); ++t)
    for (const int substeps : {0, 16}) {
      CAPTURE(t);
      CAPTURE(substeps);
      auto p = paper_nozzle_parameters<double>(100.0, 75.0);
      p.seed = 5;
      p.inner_diameter = 2.5e-3;
      auto settings = nozzle_settings(scale_shots);
      settings.target = targets[t];
      settings.multi_rate.substeps = substeps;
      settings.shot_target_friction = 0.3;
      settings.shot_shot_friction = 0.3;
      QuietShotChecker::Record record;
      Simulation sim(settings, HertzMindlinExact{}, FixedRestitution<double>(0.5),
                     HashedCellList<double>(0.1 * shot_radius), CircularNozzle<double>(p),
                     CollisionCounter{}, QuietShotChecker{&record});
      CHECK(sim.run({}) == StopReason::drained);
      CAPTURE(record.first_failure);
      CHECK(record.failures == 0);
      CHECK(sim.observer<CollisionCounter>().shot_shot > 0);
      CHECK(sim.observer<CollisionCounter>().shot_target >= scale_shots);
      if (substeps == 0) {  // most shots are left out, at most steps
        CHECK(2 * record.left_out > record.present);
        CHECK(double(record.listed_steps) > 0.9 * double(record.steps));
      } else {  // multi-rate stepping keeps the far shots out of the particle store itself
        CHECK(record.listed_steps == 0);
      }
    }
}

namespace {

/// Counts, per shot id, the steps at which shots_to_check() lists the shot.
struct ListedCounter {
  std::map<ParticleStore<double>::id_type, int>* listed;
  template <class Sim>
  void on_step(const Sim& sim) const {
    if (const auto* shots = sim.shots_to_check())
      for (const std::uint32_t i : *shots) ++(*listed)[sim.particles().id(i)];
  }
};

}  // namespace

TEST_CASE("quiet shots around the cube: straight paths onto each face, past its edges, away") {
  // Shots aimed at the cube's faces from every side (axis-aligned velocities too, so zero
  // components), and shots whose straight paths pass it, run parallel to its top face or
  // leave it: each one left out must be clear of the target and inside the domain (the
  // checker), and a shot whose path never comes within the contact test's reach of the cube
  // is listed at a handful of steps only, not at a test every few hundred steps that a bound
  // from its distance alone would ask for.
  const double dt = 0.2 * rayleigh_time_step(shot_radius, Material<double>::steel());
  SceneSettings<double> settings;
  settings.time_step = dt;
  settings.target = Box<double>(V3(-15e-3, -15e-3, -30e-3), V3(15e-3, 15e-3, 0));
  settings.domain_lower = V3(-25e-3, -25e-3, -40e-3);
  settings.domain_upper = V3(25e-3, 25e-3, 12e-3);
  const double v = 50;
  const std::vector<std::pair<V3, V3>> onto = {  // position (mm), velocity (m/s)
      {V3(-20, 0, -15), V3(v, 0, 0)},   {V3(20, 3, -10), V3(-v, 0, 0)},
      {V3(0, -20, -20), V3(0, v, 0)},   {V3(4, 20, -5), V3(0, -v, 0)},
      {V3(2, -3, -35), V3(0, 0, v)},    {V3(1, 1, 8), V3(0, 0, -v)},
      {V3(-19, -19, 4), V3(v, v, -v)},  {V3(-18, 10, 3), V3(v, -0.3 * v, -v)}};
  const std::vector<std::pair<V3, V3>> past = {
      {V3(-16, 0, 10), V3(0, 0, -v)},         // beside the -x face, 1 mm out, down the side
      {V3(-22, -12, 6), V3(v, -v, -v)},       // past the corner (-15, -15, 0), 3 mm clear
      {V3(-20, 5, 1.5), V3(v, 0, 0)},         // parallel to the top face, 1.2 mm above it
      {V3(3, -2, 1), V3(0.2 * v, 0.1 * v, v)}};  // away from the top face
  std::vector<ScheduledShot<double>> shots;
  for (const auto* group : {&onto, &past})
    for (const auto& [x, u] : *group)  // mm to m; one every mm of flight
      shots.push_back(shot_at(1e-3 * x, u, 1e-3 * double(shots.size()) / v));
  settings.shot_limit = shots.size();
  QuietShotChecker::Record record;
  std::map<ParticleStore<double>::id_type, int> listed;
  Simulation sim(settings, HertzExact{}, FixedRestitution<double>(0.5), NoPairs{},
                 ShotList<double>(shots), CollisionCounter{}, QuietShotChecker{&record},
                 ListedCounter{&listed});
  CHECK(sim.run({}) == StopReason::drained);
  CAPTURE(record.first_failure);
  CHECK(record.failures == 0);
  CHECK(sim.observer<CollisionCounter>().shot_target == onto.size());
  CHECK(double(record.listed_steps) > 0.9 * double(record.steps));
  for (std::size_t k = 0; k < past.size(); ++k) {
    CAPTURE(k);
    const auto id = ParticleStore<double>::id_type(onto.size() + k);
    CHECK(listed[id] >= 1);  // at least when it enters
    CHECK(listed[id] <= 4);
  }
}

TEST_CASE("a force set through particles() acts in the next half-kick, then the evaluation clears it") {
  // Two free shots, far from the target and from each other, no gravity: after a step (an
  // evaluation lists no pushed shot), a force put on one of them changes its velocity by
  // F dt / (2 m) in the next step's first half-kick and by nothing after.
  const double dt = 1e-7;
  auto settings = cube_settings(dt);
  settings.shot_limit = 2;
  ShotList<double> list({shot_at(V3(0, 0, 0.2), V3(0, 0, 1)), shot_at(V3(0.1, 0, 0.2), V3(0, 0, 1))});
  Simulation sim(settings, HertzExact{}, FixedRestitution<double>(0.6), NoPairs{}, std::move(list));
  sim.step();
  sim.step();
  REQUIRE(sim.particles().size() == 2);
  const std::size_t i = sim.particles().index_of(0), j = sim.particles().index_of(1);
  const V3 force(2e-3, -1e-3, 0);
  sim.particles().force.set(i, force);
  sim.step();
  const V3 expected = V3(0, 0, 1) + (dt / 2 / shot_mass) * force;
  CHECK((V3(sim.particles().velocity[i]) - expected).norm() <= 1e-15);
  CHECK(V3(sim.particles().velocity[j]) == V3(0, 0, 1));
  sim.step();
  sim.step();
  CHECK((V3(sim.particles().velocity[i]) - expected).norm() <= 1e-15);
  CHECK(V3(sim.particles().force[i]) == V3::Zero());
}

TEST_CASE("run stops on simulated time and on shots emitted; step() drives it by hand") {
  auto p = paper_nozzle_parameters<double>();
  Simulation sim(nozzle_settings(1000), HertzExact{}, FixedRestitution<double>(0.4), NoPairs{},
                 CircularNozzle<double>(p));
  StopConditions<double> stop;
  stop.shots_emitted = 5;
  CHECK(sim.run(stop) == StopReason::shots_emitted);
  CHECK(sim.shots_emitted() == 5);
  const double dt = sim.settings().time_step;
  const auto steps = sim.steps();
  sim.step();
  CHECK(sim.steps() == steps + 1);
  CHECK(sim.time() == doctest::Approx(double(steps + 1) * dt).epsilon(1e-15).scale(0));
  StopConditions<double> until;
  until.simulated_time = sim.time() + 10.5 * dt;
  CHECK(sim.run(until) == StopReason::simulated_time);
  CHECK(sim.steps() == steps + 12);
  CHECK(sim.run({}, [](const auto&) { return false; }) == StopReason::callback);
  StopConditions<double> impacts;
  impacts.target_impacts = 3;
  CHECK(sim.run(impacts) == StopReason::target_impacts);
  CHECK(sim.target_impacts() == 3);
}

TEST_CASE("invalid settings name the setting") {
  auto s = single_shot_settings(1e-9);
  s.time_step = -1;
  const auto make = [](const SceneSettings<double>& settings) {
    return Simulation(settings, HertzExact{}, FixedRestitution<double>(0.4), NoPairs{},
                      ShotList<double>({}));
  };
  CHECK_THROWS_WITH_AS(make(s), doctest::Contains("time_step"), peendem::invalid_argument);
  s = single_shot_settings(1e-9);
  s.shot_shot_restitution = 1.5;
  CHECK_THROWS_WITH_AS(make(s), doctest::Contains("shot_shot_restitution"),
                       peendem::invalid_argument);
  s = single_shot_settings(1e-9);
  s.domain_lower.x() = 1;
  CHECK_THROWS_WITH_AS(make(s), doctest::Contains("domain_lower"), peendem::invalid_argument);
}

// What a scene leaves out has no storage.
namespace {
using Lean = Simulation<double, HertzExact, FixedRestitution<double>, NoPairs, ShotList<double>>;
using Logged = Simulation<double, HertzExact, FixedRestitution<double>, NoPairs, ShotList<double>,
                          ImpactLog<double>>;
using Full = Simulation<double, HertzMindlinExact, ImpactCountTable<double>, AllPairs,
                        ShotList<double>, ImpactLog<double>>;
static_assert(std::is_empty_v<Lean::pair_contact_storage>);
static_assert(std::is_empty_v<Lean::spot_storage>);
static_assert(std::is_empty_v<Lean::observer_storage>);
static_assert(!std::is_empty_v<Full::pair_contact_storage>);
static_assert(!std::is_empty_v<Full::spot_storage>);
static_assert(sizeof(Logged) >= sizeof(Lean) + sizeof(ImpactLog<double>));
static_assert(sizeof(Full) >= sizeof(Lean) + sizeof(Full::pair_contact_storage) +
                                  sizeof(SpotCounter<double>) + sizeof(ImpactLog<double>));
// The tangential spring exists only with a law that needs it.
static_assert(sizeof(Lean::TargetEpisode) + sizeof(MindlinTangential::History<double>) <=
              sizeof(Full::TargetEpisode));
}  // namespace

TEST_CASE("the static checks above compiled") { CHECK(true); }

TEST_CASE("a float scene runs the same physics") {
  using V3f = Eigen::Vector3f;
  const float v = 100, e = 0.4f, radius = float(shot_radius), mass = float(shot_mass);
  const double t_c = hertz_contact_duration(steel_on_steel_wall(), double(v));
  ScheduledShot<float> s;
  s.particle.position = V3f(0, 0, radius + 2e-6f);
  s.particle.velocity = V3f(0, 0, -v);
  s.particle.radius = radius;
  s.particle.mass = mass;
  SceneSettings<float> settings;
  settings.time_step = float(t_c / 500);
  settings.domain_upper = V3f(1, 1, radius + 2e-5f);
  settings.shot_limit = 1;
  Simulation sim(settings, HertzExact{}, FixedRestitution<float>(e), NoPairs{},
                 ShotList<float>({s}), ImpactLog<float>{});
  sim.run({});
  const auto& log = sim.observer<ImpactLog<float>>().records();
  REQUIRE(log.size() == 1);
  CHECK(log[0].impact_speed == v);
  CHECK(log[0].rebound_velocity.z() / v == doctest::Approx(e).epsilon(1e-2).scale(0));
}
