// Tests of observe/stability_guard.hpp: each guard stops a scene that breaks its check (a NaN
// injected into a state, a step far too long for the speed, a shot behind the target, energy
// injected from outside) with a peendem::simulation_error naming the check, the shot, the step
// and the quantity; its limits are the ones given (an elastic impact's Hertz overlap on either
// side of the limit); a healthy paper-like scene runs clean, with the same impact log as
// without the guard; and a left-out guard costs no storage.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "support/invalid_argument.hpp"
#include "support/scene_shots.hpp"
#include "peendem/contact/contact_law.hpp"
#include "peendem/core/time_step.hpp"
#include "peendem/emit/circular_nozzle.hpp"
#include "peendem/emit/shot_list.hpp"
#include "peendem/observe/impact_log.hpp"
#include "peendem/observe/stability_guard.hpp"
#include "peendem/restitution/fixed.hpp"
#include "peendem/scene/paper_scene.hpp"
#include "peendem/scene/simulation.hpp"
#include "peendem/spatial/cell_list.hpp"
#include "peendem/spatial/no_pairs.hpp"

using namespace peendem;
using V3 = Eigen::Vector3d;
using peendem_test::shot_at;

namespace {

#ifdef PEENDEM_SANITIZE
constexpr std::size_t paper_shots = 40;
#else
constexpr std::size_t paper_shots = 400;
#endif

constexpr double radius = peendem_test::shot_radius;
const double mass = peendem_test::shot_mass;
const double rayleigh = rayleigh_time_step(radius, Material<double>::steel());

SceneSettings<double> small_settings(double dt, std::size_t shots = 1) {
  SceneSettings<double> s;
  s.time_step = dt;
  s.shot_limit = shots;  // drained once these have left
  s.domain_lower = V3(-0.05, -0.05, -0.05);
  s.domain_upper = V3(0.05, 0.05, 0.05);
  s.resolved_steps_per_contact = 0;  // dt-sampled contacts: a long step shows in the overlap
  return s;
}

/// The message of the simulation_error that f() throws; empty if it throws none.
template <class F>
std::string guard_message(F&& f) {
  try {
    f();
  } catch (const simulation_error& e) {
    return e.what();
  }
  return {};
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

/// The number after `key` in `text` (NaN if absent).
double number_after(const std::string& text, const std::string& key) {
  const auto at = text.find(key);
  if (at == std::string::npos) return std::numeric_limits<double>::quiet_NaN();
  return std::strtod(text.c_str() + at + key.size(), nullptr);
}

StopConditions<double> steps(std::uint64_t n) {
  StopConditions<double> stop;
  stop.steps = n;
  stop.drained = false;
  return stop;
}

/// Two shots falling freely onto the plane z = 0 (far above it for the steps run here).
template <class... Guards>
auto free_flight(Guards... guards) {
  ShotList<double> list({shot_at(V3(0, 0, 5e-3), V3(0, 0, -10)),
                         shot_at(V3(2e-3, 0, 5e-3), V3(0, 0, -10))});
  return Simulation(small_settings(0.2 * rayleigh, 2), HertzExact{},
                    FixedRestitution<double>(0.4), NoPairs{}, std::move(list), guards...);
}

}  // namespace

TEST_CASE("guard limits are validated and name the parameter") {
  using peendem_test::parameter_of;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK(parameter_of([] { OverlapGuard<double>(0.0); }) == "max_overlap_fraction");
  CHECK(parameter_of([] { OverlapGuard<double>(1.5); }) == "max_overlap_fraction");
  CHECK(parameter_of([&] { OverlapGuard<double>{nan}; }) == "max_overlap_fraction");
  CHECK(parameter_of([] { TunnellingGuard<double>(-0.1); }) == "max_step_fraction");
  CHECK(parameter_of([&] { TunnellingGuard<double>{nan}; }) == "max_step_fraction");
  CHECK(parameter_of([] { EnergyGrowthGuard<double>(0.0); }) == "relative_tolerance");
  CHECK(parameter_of([] { EnergyGrowthGuard<double>(1e-2, 0); }) == "check_every_steps");
  CHECK(parameter_of([] { OverlapGuard<double>(1.0); }) == "(no throw)");
  CHECK(parameter_of([] { TunnellingGuard<double>(1.0); }) == "(no throw)");
}

TEST_CASE("guards are compile-time options: composition traits and no storage when empty") {
  static_assert(std::is_empty_v<FiniteStateGuard<double>>);
  static_assert(std::is_empty_v<StabilityGuard<FiniteStateGuard<double>>>);
  static_assert(std::is_empty_v<StabilityGuard<>>);
  static_assert(sizeof(StabilityGuard<OverlapGuard<double>>) == sizeof(double));
  using All = DefaultStabilityGuard<double>;
  static_assert(All::checks(GuardKind::finite_state) && All::checks(GuardKind::tunnelling) &&
                All::checks(GuardKind::overlap) && All::checks(GuardKind::energy_growth));
  using Some = StabilityGuard<FiniteStateGuard<double>, OverlapGuard<double>>;
  static_assert(Some::checks(GuardKind::overlap) && !Some::checks(GuardKind::energy_growth) &&
                !Some::checks(GuardKind::tunnelling));
  // An observer list without a guard: the scene is no larger than with an empty guard.
  using Bare = decltype(free_flight());
  using WithEmpty = decltype(free_flight(FiniteStateGuard<double>{}));
  static_assert(sizeof(Bare) == sizeof(WithEmpty));
  CHECK(Some{}.get<OverlapGuard<double>>().max_overlap_fraction() == 0.5);
}

/// Sets a shot's velocity to NaN at the end of one step, before the guards after it run: as a
/// NaN contact force would in the step's last kick (a test-only observer; it must come first).
struct NanInjector {
  std::uint64_t at_step = 0;
  std::uint64_t shot_id = 0;
  template <class Sim>
  void on_step(const Sim& s) const {
    if (s.steps() != at_step) return;
    auto& store = const_cast<Sim&>(s).particles();
    store.velocity.set(store.index_of(shot_id), V3(std::numeric_limits<double>::quiet_NaN(), 0, -10));
  }
};

TEST_CASE("finite_state: a NaN velocity within a step stops the run, naming shot and step") {
  for (const bool alone : {true, false}) {
    CAPTURE(alone);
    const auto check = [&](auto sim) {
      const std::string m = guard_message([&] { sim.run(steps(10)); });
      CAPTURE(m);
      CHECK(contains(m, "stability guard 'finite_state': shot 1, step 4, t = "));
      CHECK(number_after(m, "t = ") == doctest::Approx(4 * 0.2 * rayleigh).epsilon(1e-8).scale(0));
      CHECK(contains(m, "velocity = (nan, 0, -10) is not finite"));
      CHECK(sim.steps() == 4);  // stopped at the step that made it
    };
    if (alone) check(free_flight(NanInjector{4, 1}, FiniteStateGuard<double>{}));
    else check(free_flight(NanInjector{4, 1}, DefaultStabilityGuard<double>{}));
  }
}

TEST_CASE("finite_state: states made non-finite between steps from outside") {
  {  // an angular velocity does not move the shot: it is still there to be named
    auto sim = free_flight(FiniteStateGuard<double>{});
    sim.run(steps(3));
    sim.particles().angular_velocity.set(sim.particles().index_of(1),
                                         V3(0, std::numeric_limits<double>::infinity(), 0));
    const std::string m = guard_message([&] { sim.run(steps(10)); });
    CAPTURE(m);
    CHECK(contains(m, "'finite_state': shot 1, step 4,"));
    CHECK(contains(m, "angular_velocity = (0, inf, 0) is not finite"));
  }
  {  // a velocity drifts the shot to a NaN position, which fails every domain test: the scene
     // itself stops there, naming the shot, instead of removing it as if it had left
    auto sim = free_flight(FiniteStateGuard<double>{});
    sim.run(steps(3));
    sim.particles().velocity.set(0, V3(std::numeric_limits<double>::quiet_NaN(), 0, -10));
    const std::string m = guard_message([&] { sim.run(steps(10)); });
    CAPTURE(m);
    CHECK(contains(m, "shot 0 at step 4"));
    CHECK(contains(m, "non-finite state: position (nan, 0,"));
    CHECK(sim.particles().size() == 2);  // nothing was removed
  }
}

TEST_CASE("finite_state's one-pass test: any NaN or infinity in any of the arrays, at any index") {
  // 9 arrays (velocity, angular velocity, position) of every length up to 19, so that the
  // vector body and every tail length are exercised; finite extremes must pass.
  constexpr double big = std::numeric_limits<double>::max();
  const double finite[] = {0.0, -0.0, big, -big, std::numeric_limits<double>::denorm_min(), 1e-300,
                           -123.5};
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(),
                        std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity()};
  for (std::size_t n = 1; n <= 19; ++n) {
    std::vector<std::vector<double>> data(9, std::vector<double>(n));
    for (std::size_t k = 0; k < 9; ++k)
      for (std::size_t i = 0; i < n; ++i) data[k][i] = finite[(3 * k + i) % 7];
    const double* arrays[9];
    for (std::size_t k = 0; k < 9; ++k) arrays[k] = data[k].data();
    CHECK(peendem::detail::any_not_finite(arrays, n) == 0u);
    for (std::size_t k = 0; k < 9; ++k)
      for (std::size_t i = 0; i < n; ++i)
        for (const double b : bad) {
          const double kept = data[k][i];
          data[k][i] = b;
          INFO("n = ", n, ", array ", k, ", index ", i, ", value ", b);
          CHECK(peendem::detail::any_not_finite(arrays, n) == 1u);
          data[k][i] = kept;
        }
  }
}

namespace {
/// What FiniteStateGuard reads of a scene, with a ledger set by hand and no shots.
struct LedgerScene {
  ParticleStore<double> store;
  EnergyLedger<double> ledger;
  [[nodiscard]] const ParticleStore<double>& particles() const { return store; }
  [[nodiscard]] const EnergyLedger<double>& energy() const { return ledger; }
  [[nodiscard]] std::uint64_t steps() const { return 7; }
  [[nodiscard]] double time() const { return 1.5e-6; }
};
}  // namespace

TEST_CASE("finite_state: a non-finite ledger term stops the run; an overflowing total does not") {
  const FiniteStateGuard<double> guard;
  LedgerScene scene;
  CHECK(guard_message([&] { guard.on_step(scene); }).empty());
  // Every sum finite, their total beyond the largest double (it is tested first): no stop.
  constexpr double big = std::numeric_limits<double>::max();
  scene.ledger = {big, -big, big, big, -big};
  CHECK(guard_message([&] { guard.on_step(scene); }).empty());
  double EnergyLedger<double>::*const sums[] = {
      &EnergyLedger<double>::emitted, &EnergyLedger<double>::removed,
      &EnergyLedger<double>::gravity_work, &EnergyLedger<double>::shot_target_work,
      &EnergyLedger<double>::shot_shot_work};
  const char* names[] = {"emitted", "removed", "gravity_work", "shot_target_work",
                         "shot_shot_work"};
  for (std::size_t k = 0; k < 5; ++k)
    for (const double bad : {std::numeric_limits<double>::quiet_NaN(),
                             std::numeric_limits<double>::infinity()}) {
      scene.ledger = {1.0, 0.5, 0.0, -0.25, -0.125};
      scene.ledger.*sums[k] = bad;
      const std::string m = guard_message([&] { guard.on_step(scene); });
      CAPTURE(m);
      CHECK(contains(m, "'finite_state': shot unknown (removed from the scene), step 7,"));
      CHECK(contains(m, std::string("energy ledger ") + names[k] + " = "));
      CHECK(contains(m, "is not finite"));
    }
}

TEST_CASE("tunnelling: a step far too long for the speed; overlap: the contact it overruns") {
  const double v = 100, dt = 2e-6;  // |v| dt = 0.2 mm = 0.69 R per step
  const auto make = [&](const V3& start, auto guard) {
    ShotList<double> list({shot_at(start, V3(0, 0, -v))});
    return Simulation(small_settings(dt), HertzExact{}, FixedRestitution<double>(0.4), NoPairs{},
                      std::move(list), guard);
  };
  {  // free flight, far from the target
    auto sim = make(V3(0, 0, 0.02), DefaultStabilityGuard<double>{});
    const std::string m = guard_message([&] { sim.run({}); });
    CAPTURE(m);
    CHECK(contains(m, "'tunnelling': shot 0, step 1,"));
    CHECK(number_after(m, "|v| dt / radius = ") == doctest::Approx(v * dt / radius).epsilon(1e-8).scale(0));
    CHECK(number_after(m, "exceeds the limit ") == 0.5);
    auto loose = make(V3(0, 0, 0.02), TunnellingGuard<double>(0.7));
    CHECK(guard_message([&] { loose.run(steps(20)); }).empty());
  }
  // 1 um above the plane: after one drift the overlap is 199 um = 0.686 R (no force acted yet).
  // The guards see it after the step's last kick, which the overlap has made a runaway speed;
  // the overlap guard, first in the default order, names the cause.
  const double gap = 1e-6;
  for (const bool alone : {true, false}) {
    CAPTURE(alone);
    const std::string m = alone ? guard_message([&] {
      auto sim = make(V3(0, 0, radius + gap), OverlapGuard<double>{});
      sim.run({});
    })
                                : guard_message([&] {
                                    auto sim = make(V3(0, 0, radius + gap),
                                                    DefaultStabilityGuard<double>{});
                                    sim.run({});
                                  });
    CAPTURE(m);
    CHECK(contains(m, "'overlap': shot 0, step 1,"));
    CHECK(number_after(m, "overlap / radius = ") ==
          doctest::Approx((v * dt - gap) / radius).epsilon(1e-8).scale(0));
  }
  auto behind_overlap = make(V3(0, 0, radius + gap), TunnellingGuard<double>{});
  CHECK(contains(guard_message([&] { behind_overlap.run({}); }), "'tunnelling': shot 0, step 1,"));
}

TEST_CASE("overlap limit against Hertz: an elastic impact passes 1 % above d_max/R, not 1 % below") {
  const double v = 100;
  const auto pair = sphere_wall(Material<double>::steel(), radius, mass, Material<double>::steel());
  // Elastic Hertz sphere on flat: d_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5) (scene.md).
  const double d_max = std::pow(15 * mass * v * v / (16 * pair.effective_youngs_modulus * std::sqrt(radius)),
                                0.4);
  CHECK(d_max == doctest::Approx(2.7573e-5).epsilon(1e-4).scale(0));
  const double dt = hertz_contact_duration(pair, v) / 400;
  const auto run = [&](double limit) {
    ShotList<double> list({shot_at(V3(0, 0, radius + 1e-6), V3(0, 0, -v))});
    Simulation sim(small_settings(dt), HertzElastic{}, FixedRestitution<double>(1.0), NoPairs{},
                   std::move(list),
                   StabilityGuard<OverlapGuard<double>, EnergyGrowthGuard<double>>(
                       OverlapGuard<double>(limit), EnergyGrowthGuard<double>(1e-3, 1)));
    return guard_message([&] { sim.run({}); });
  };
  const std::string clean = run(1.01 * d_max / radius);
  CHECK_MESSAGE(clean.empty(), clean);
  const std::string m = run(0.99 * d_max / radius);
  CAPTURE(m);
  CHECK(contains(m, "'overlap': shot 0,"));
  CHECK(number_after(m, "overlap / radius = ") > 0.99 * d_max / radius);
  CHECK(number_after(m, "overlap / radius = ") <= d_max / radius);
}

TEST_CASE("a shot behind the target face is reported: plane, rectangle within its extent, box") {
  const auto make = [](TargetGeometry<double> target, const V3& at, auto guard) {
    auto settings = small_settings(0.2 * rayleigh, 2);
    settings.target = target;
    ShotList<double> list({shot_at(V3(1e-3, 1e-3, 1e-3), V3(0, 0, 0)), shot_at(at, V3(1, 0, 0))});
    return Simulation(settings, HertzExact{}, FixedRestitution<double>(0.4), NoPairs{},
                      std::move(list), guard);
  };
  const Plane<double> plane(V3::Zero(), V3::UnitZ());
  const Rectangle<double> rect(V3::Zero(), V3::UnitZ(), V3::UnitX(), 5e-3, 5e-3);
  const Box<double> box(V3(-15e-3, -15e-3, -30e-3), V3(15e-3, 15e-3, -2e-3));
  struct Case {
    TargetGeometry<double> target;
    V3 at;
    const char* wall;
    double depth;
  };
  const Case cases[] = {{plane, V3(0, 0, -1e-4), "plane", 1e-4},
                        {rect, V3(4e-3, -4e-3, -3e-4), "rectangle", 3e-4},
                        {box, V3(0, 0, -2.5e-3), "box", 0.5e-3}};
  for (const Case& c : cases) {
    CAPTURE(c.wall);
    auto alone = make(c.target, c.at, TunnellingGuard<double>{});
    std::string m = guard_message([&] { alone.run(steps(5)); });
    CAPTURE(m);
    CHECK(contains(m, "'tunnelling': shot 1, step 1,"));
    CHECK(contains(m, std::string("behind the target face (") + c.wall + ")"));
    CHECK(number_after(m, ") by ") == doctest::Approx(c.depth).epsilon(1e-9).scale(0));
    // In the default order the overlap guard comes first: a centre behind the face is an
    // overlap of radius + depth.
    auto all = make(c.target, c.at, DefaultStabilityGuard<double>{});
    m = guard_message([&] { all.run(steps(5)); });
    CHECK(contains(m, "'overlap': shot 1, step 1,"));
    CHECK(number_after(m, "overlap / radius = ") ==
          doctest::Approx((radius + c.depth) / radius).epsilon(1e-7).scale(0));
    // Off: one step (the next would fly off at the speed the huge overlap gives it).
    auto off = make(c.target, c.at, TunnellingGuard<double>(0.5, /*check_behind_target*/ false));
    CHECK(guard_message([&] { off.run(steps(1)); }).empty());
  }
  // Behind a rectangle's plane but beyond its edge: open space, no report.
  auto beside = make(rect, V3(8e-3, 0, -3e-4), TunnellingGuard<double>{});
  CHECK(guard_message([&] { beside.run(steps(5)); }).empty());
}

TEST_CASE("energy_growth: kinetic energy injected from outside is caught at the next check") {
  const double v = 10;
  {
    auto sim = free_flight(DefaultStabilityGuard<double>{});
    CHECK(guard_message([&] { sim.run(steps(300)); }).empty());  // free flight: balanced
  }
  auto sim = free_flight(DefaultStabilityGuard<double>{});
  sim.run(steps(10));
  const std::size_t i = sim.particles().index_of(1);
  sim.particles().velocity.set(i, V3(0, 0, -2 * v));  // 4x its kinetic energy, unbooked
  const std::string m = guard_message([&] { sim.run(steps(300)); });
  CAPTURE(m);
  CHECK(contains(m, "'energy_growth': shot 1, step 64,"));  // default: every 64 steps
  CHECK(contains(m, "energy entered unbooked"));
  const double ke = 0.5 * mass * (v * v + 4 * v * v), emitted = 0.5 * mass * 2 * v * v;
  CHECK(number_after(m, "kinetic energy = ") == doctest::Approx(ke).epsilon(1e-8).scale(0));
  CHECK(number_after(m, "the ledger's balance (") == doctest::Approx(emitted).epsilon(1e-8).scale(0));
  CHECK(number_after(m, "exceeds the limit ") == doctest::Approx(emitted * (1 + 1e-9)).epsilon(1e-8).scale(0));
  CHECK(number_after(m, "this shot has ") == doctest::Approx(0.5 * mass * 4 * v * v).epsilon(1e-8).scale(0));
}

/// Sets a ballistically flying shot's velocity at the end of one step, unbooked (a test-only
/// observer, before the guards; multi-rate stepping gives no mutable access to those shots).
struct BallisticKick {
  std::uint64_t at_step = 0;
  std::uint64_t shot_id = 0;
  V3 velocity = V3::Zero();
  template <class Sim>
  void on_step(const Sim& s) const {
    if (s.steps() < at_step || done) return;
    auto& store = const_cast<ParticleStore<double>&>(s.ballistic_particles());
    REQUIRE(store.index_of(shot_id) < store.size());
    store.velocity.set(store.index_of(shot_id), velocity);
    done = true;
  }
  mutable bool done = false;
};

TEST_CASE("energy_growth: the culprit named may be a shot flying ballistically (multi-rate)") {
  const double v = 10;
  auto settings = small_settings(0.2 * rayleigh, 2);
  settings.multi_rate.substeps = 8;
  ShotList<double> list({shot_at(V3(0, 0, 5e-3), V3(0, 0, -v)),
                         shot_at(V3(2e-3, 0, 5e-3), V3(0, 0, -v))});
  Simulation sim(settings, HertzExact{}, FixedRestitution<double>(0.4), NoPairs{},
                 std::move(list), BallisticKick{16, 1, V3(0, 0, -2 * v)},
                 EnergyGrowthGuard<double>(1e-2, 1));
  const std::string m = guard_message([&] { sim.run(steps(400)); });
  CAPTURE(m);
  REQUIRE(sim.particles().empty());  // both shots fly ballistically: none is fine-stepped
  CHECK(contains(m, "'energy_growth': shot 1,"));
  CHECK(contains(m, "energy entered unbooked"));
  CHECK(number_after(m, "this shot has ") == doctest::Approx(0.5 * mass * 4 * v * v).epsilon(1e-8).scale(0));
}

/// A contact law with its damping sign flipped: each contact gives energy back (CoR ~ 1/e).
struct GainingLaw : HertzExact {
  ContactCoefficients<double> coefficients(const PairProperties<double>& p, double e, double e_t,
                                           double mu, int steps_per_contact = 0) const {
    auto c = HertzExact::coefficients(p, e, e_t, mu, steps_per_contact);
    c.normal_damping = -c.normal_damping;
    return c;
  }
};

/// A contact law whose stiffness is multiplied by `factor` (infinite: a non-finite force).
struct StiffenedLaw : HertzExact {
  double factor = 1;
  ContactCoefficients<double> coefficients(const PairProperties<double>& p, double e, double e_t,
                                           double mu, int steps_per_contact = 0) const {
    auto c = HertzExact::coefficients(p, e, e_t, mu, steps_per_contact);
    c.stiffness *= factor;
    c.sqrt_mass_stiffness *= std::sqrt(factor);
    return c;
  }
};

TEST_CASE("the guards check the shots a contact pushed while the others fly quietly") {
  // Without gravity the scene lists the shots a step may have changed (shots_to_check()), and
  // the guards check only those. Shot 0 flies onto the plane, shot 1 far from everything; a
  // stiffened law makes shot 0's first contact fling it (tunnelling) or give it an infinite
  // velocity (finite_state). The guard must stop the run at that contact's step, in the
  // listed mode, naming shot 0.
  const double dt = 0.2 * rayleigh;
  // Touches after 100 drifts at 10 m/s, half a drift deep after the 101st.
  const double height = radius + 100.5 * 10 * dt;
  for (const double factor : {1e8, std::numeric_limits<double>::infinity()}) {
    CAPTURE(factor);
    ShotList<double> list({shot_at(V3(0, 0, height), V3(0, 0, -10)),
                           shot_at(V3(0.02, 0, 0.03), V3(0, 0, 1))});
    auto settings = small_settings(dt, 2);
    settings.gravity = V3::Zero();
    const auto check = [&](auto sim) {
      bool listed_before = false;  // shots_to_check() was there at the step before the stop
      const std::string m = guard_message([&] {
        sim.run(steps(1000), [&](const auto& s) { listed_before = s.shots_to_check() != nullptr; });
      });
      CAPTURE(m);
      CHECK(listed_before);
      REQUIRE(sim.shots_to_check() != nullptr);
      CHECK(*sim.shots_to_check() == std::vector<std::uint32_t>{0});
      CHECK(sim.steps() > 90);
      CHECK(sim.steps() < 110);
      CHECK(contains(m, "shot 0, step " + std::to_string(sim.steps()) + ","));
      return m;
    };
    StiffenedLaw law;
    law.factor = factor;
    if (std::isfinite(factor)) {
      const std::string m = check(Simulation(settings, law, FixedRestitution<double>(0.5),
                                             NoPairs{}, list, TunnellingGuard<double>{}));
      CHECK(contains(m, "'tunnelling'"));
    } else {
      const std::string m = check(Simulation(settings, law, FixedRestitution<double>(0.5),
                                             NoPairs{}, list, FiniteStateGuard<double>{}));
      CHECK(contains(m, "'finite_state'"));
      CHECK(contains(m, "velocity = ("));
    }
  }
}

TEST_CASE("energy_growth: contacts that make energy (a law with the damping's sign flipped)") {
  // The ledger books the gain as contact work, so only the dissipation bound can see it.
  ShotList<double> list({shot_at(V3(0, 0, radius + 1e-6), V3(0, 0, -10))});
  Simulation sim(small_settings(0.02 * rayleigh), GainingLaw{}, FixedRestitution<double>(0.5),
                 NoPairs{}, std::move(list), EnergyGrowthGuard<double>(1e-2, 1));
  const std::string m = guard_message([&] { sim.run({}); });
  CAPTURE(m);
  CHECK(contains(m, "'energy_growth': shot 0,"));
  CHECK(contains(m, "contacts made energy"));
  // Stopped within the contact: as soon as the gain passed 1 % of the shot's energy.
  const double emitted = 0.5 * mass * 100;
  CHECK(number_after(m, "kinetic energy = ") > 1.01 * emitted);
  CHECK(number_after(m, "kinetic energy = ") < 1.05 * emitted);
}

TEST_CASE("the paper's scene runs clean under every guard, with the same log as without") {
  for (const double angle : {90.0, 45.0}) {
    CAPTURE(angle);
    const PaperScene<double> scene = paper_scene<double>(100.0, angle, paper_shots);
    const auto& nozzle = scene.nozzle;
    const auto& settings = scene.settings;
    const auto run = [&](auto guard) {
      Simulation sim(settings, HertzMindlinExact{}, FixedRestitution<double>(0.4),
                     HashedCellList<double>(0.5e-3), CircularNozzle<double>(nozzle),
                     ImpactLog<double>{}, guard);
      sim.run({});
      CHECK(sim.shots_emitted() == paper_shots);
      CHECK(sim.particles().empty());
      std::ostringstream csv;
      sim.template observer<ImpactLog<double>>().write_csv(csv);
      return csv.str();
    };
    std::string guarded;
    const auto strict = StabilityGuard<FiniteStateGuard<double>, TunnellingGuard<double>,
                                       OverlapGuard<double>, EnergyGrowthGuard<double>>(
        {}, TunnellingGuard<double>(0.1), OverlapGuard<double>(0.3),
        EnergyGrowthGuard<double>(1e-3, 1));
    CHECK_NOTHROW(guarded = run(strict));
    CHECK(guarded == run(StabilityGuard<>{}));
    CHECK(guarded.size() > 100 * paper_shots / 2);  // it did log impacts
  }
}

/// The little of a scene EnergyGrowthGuard reads, with the step count set by the test: a
/// multi-rate scene's observers see steps that skip ahead (a ballistic jump).
struct SkippingScene {
  std::uint64_t step = 0;
  double kinetic = 0;
  EnergyLedger<double> ledger;
  ParticleStore<double> store;
  [[nodiscard]] std::uint64_t steps() const { return step; }
  [[nodiscard]] double time() const { return 1e-7 * double(step); }
  [[nodiscard]] const EnergyLedger<double>& energy() const { return ledger; }
  [[nodiscard]] double kinetic_energy() const { return kinetic; }
  [[nodiscard]] const ParticleStore<double>& particles() const { return store; }
};

TEST_CASE("energy_growth: checked once per interval even when the steps seen skip its multiples") {
  const EnergyGrowthGuard<double> guard(1e-2, 64);
  SkippingScene scene;
  scene.ledger.emitted = 1.0;
  const auto message_at = [&](std::uint64_t step, double kinetic) {
    scene.step = step, scene.kinetic = kinetic;
    return guard_message([&] { guard.on_step(scene); });
  };
  CHECK(message_at(40, 2.0).empty());   // before the first multiple of 64: no check yet
  CHECK(message_at(70, 1.0).empty());   // past 64: checked, balanced
  CHECK(message_at(100, 2.0).empty());  // the interval 64..127 was checked already
  const std::string m = message_at(130, 2.0);  // a jump from 100 over 128: checked at 130
  CAPTURE(m);
  CHECK(contains(m, "'energy_growth': shot none (no shot in the scene), step 130,"));
  CHECK(number_after(m, "kinetic energy = ") == 2.0);
  CHECK(message_at(192, 1.0).empty());  // the next multiple, hit exactly: balanced again
}
