// One impact, integrated: elastic Hertz closed forms, energy, exact restitution at the paper's
// step, Tsuji's behaviour, oblique impacts with friction (rigid-body impulse law, Chung & Ooi
// tests 5 and 7), stiff or extreme cases, and the samples a host solver takes between steps.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <utility>
#include <vector>

#include "peendem/peendem.hpp"

using namespace peendem;
using Vec = Eigen::Vector3d;

namespace {

const Material<double> steel = Material<double>::steel();

struct Case {
  Body<double> shot;
  std::optional<Body<double>> other;
  PairProperties<double> pair;
};

Case paper_shot_on_plane(double radius = 0.29e-3, const Material<double>& shot_material = steel) {
  auto shot = Body<double>::solid_sphere(radius, shot_material.density());
  return {shot, std::nullopt, sphere_wall(shot_material, radius, shot.mass, steel)};
}
Case paper_shot_pair() {
  auto shot = Body<double>::solid_sphere(0.29e-3, 7800.0);
  return {shot, shot, sphere_sphere(steel, shot.radius, shot.mass, steel, shot.radius, shot.mass)};
}

template <class Law, class Stepping>
ImpactResult<double> impact(const Case& c, const Law& law, Stepping stepping, double speed,
                            double angle = 90, double e = 1, double et = 1, double mu = 0) {
  return simulate_impact(law, impact_at_touch(c.shot, c.other, c.pair, speed, angle, e, et, mu),
                         stepping);
}

double relative_error(double value, double reference) { return std::abs(value / reference - 1); }

/// The normal Hertz impact m* d'' = -k d^(3/2), d(0) = 0, d'(0) = v, by fine velocity Verlet:
/// the overlap and its rate at time t (the test's own reference).
std::pair<double, double> hertz_overlap_at(double t, double k, double effective_mass, double v) {
  const int steps = 20000;
  const double h = t / steps;
  double d = 0, rate = v, a = 0;
  for (int i = 0; i < steps; ++i) {
    rate += 0.5 * h * a;
    d += h * rate;
    a = d > 0 ? -k * d * std::sqrt(d) / effective_mass : 0.0;
    rate += 0.5 * h * a;
  }
  return {d, rate};
}

}  // namespace

TEST_CASE("elastic normal impact: overlap, force and duration within 0.5% at 40+ steps, converging") {
  for (const auto& c : {paper_shot_on_plane(), paper_shot_pair()}) {
    const bool pair = c.other.has_value();
    for (double v : {10.0, 100.0}) {
      const auto hz = hertz_impact(c.pair, v);
      double previous = 1;
      for (double steps : {40.0, 80.0, 160.0, 320.0}) {
        CAPTURE(pair);
        CAPTURE(v);
        CAPTURE(steps);
        double worst = 0;
        for (double phase : {0.0, 0.3, 0.7}) {
          const auto r = impact(c, HertzElastic{}, FixedStep{hz.contact_duration / steps, phase}, v);
          const double err = std::max({relative_error(r.max_overlap, hz.max_overlap),
                                       relative_error(r.peak_normal_force, hz.peak_force),
                                       relative_error(r.contact_duration, hz.contact_duration)});
          CHECK(err < 5e-3);
          CHECK(r.cor_normal == doctest::Approx(1.0).epsilon(1e-3).scale(0));
          worst = std::max(worst, err);
        }
        CHECK(worst < previous * 1.05);  // the error falls (or stays at round-off) as dt shrinks
        previous = worst;
      }
    }
  }
}

TEST_CASE("elastic impact recovers the kinetic energy to 1e-6 at fine steps") {
  const auto c = paper_shot_on_plane();
  const auto hz = hertz_impact(c.pair, 100.0);
  const auto r = impact(c, HertzElastic{}, FixedStep{hz.contact_duration / 2000, 0.5}, 100.0);
  CHECK(std::abs(r.kinetic_energy_out / r.kinetic_energy_in - 1) < 1e-6);
  const auto resolved = impact(c, HertzElastic{}, ResolvedContact{2000}, 100.0);
  CHECK(std::abs(resolved.kinetic_energy_out / resolved.kinetic_energy_in - 1) < 1e-6);
}

TEST_CASE("ExactRestitution delivers e within 0.2% at the paper's 20% Rayleigh step") {
  const double dt = 0.2 * rayleigh_time_step(0.29e-3, steel);
  for (const auto& c : {paper_shot_on_plane(), paper_shot_pair()})
    for (bool no_tension : {false, true}) {
      HertzExact law;
      law.damping.no_tension = no_tension;
      for (double e : {0.05, 0.1, 0.2, 0.396, 0.5, 0.763, 0.9, 0.99})
        for (double v : {1.0, 10.0, 50.0, 100.0, 200.0, 300.0}) {
          CAPTURE(no_tension);
          CAPTURE(e);
          CAPTURE(v);
          const double t_el = hertz_contact_duration(c.pair, v);
          const auto r = impact(c, law, ResolvedContact::for_step(dt, t_el), v, 90, e, e);
          CHECK(relative_error(r.cor_normal, e) < 2e-3);
          CHECK(r.max_overlap < 1.01 * hertz_impact(c.pair, v).max_overlap);  // damping only shortens it
        }
    }
}

TEST_CASE("TsujiDamping: exact with tension at fine steps, over-rebounds without tension") {
  const auto c = paper_shot_on_plane();
  const auto hz = hertz_impact(c.pair, 100.0);
  struct Row {
    double e, no_tension_expected;  // validation.md, continuous time
  };
  for (const Row row : {Row{0.1, 0.253}, Row{0.4, 0.472}, Row{0.7, 0.718}}) {
    CAPTURE(row.e);
    HertzTsuji law;
    const auto fine = FixedStep{hz.contact_duration / 1000, 0.5};
    CHECK(impact(c, law, fine, 100.0, 90, row.e, row.e).cor_normal ==
          doctest::Approx(row.e).epsilon(3e-3).scale(0));
    law.damping.no_tension = true;
    CHECK(impact(c, law, fine, 100.0, 90, row.e, row.e).cor_normal ==
          doctest::Approx(row.no_tension_expected).epsilon(5e-3).scale(0));
    // At the paper's 20% Rayleigh step (~13 steps) the fixed-step error is of order 1-5%.
    const auto coarse = FixedStep{0.2 * rayleigh_time_step(0.29e-3, steel), 0.5};
    const double coarse_cor = impact(c, law, coarse, 100.0, 90, row.e, row.e).cor_normal;
    CHECK(relative_error(coarse_cor, row.no_tension_expected) > 1e-4);
    CHECK(relative_error(coarse_cor, row.no_tension_expected) < 0.1);
  }
}

TEST_CASE("oblique impact with friction: gross sliding obeys the rigid-body impulse law") {
  const auto c = paper_shot_on_plane();
  const double mu = 0.3, v = 100.0;
  // In gross sliding J_t = mu J_n, so v_t' = v_t - mu (1 + e) v_n and w' = 5/2 mu (1 + e) v_n / R
  // with the achieved e. The spin uses the lever arm R - delta/2 (the contact plane), so it
  // falls short of the rigid value by at most delta_max / (2R).
  struct Regime {
    double e;
    bool no_tension;
  };
  for (const Regime regime : {Regime{1.0, false}, Regime{0.4, true}, Regime{0.763, true}})
    for (double theta_from_normal_deg : {5.0, 15.0, 45.0, 60.0, 70.0, 80.0}) {
      const double e = regime.e;
      HertzMindlinExact law;
      law.damping.no_tension = regime.no_tension;
      CAPTURE(e);
      CAPTURE(theta_from_normal_deg);
      const auto r = impact(c, law, ResolvedContact{64}, v, 90 - theta_from_normal_deg, e, e, mu);
      const double vn = v * std::cos(theta_from_normal_deg * std::numbers::pi / 180);
      const double vt = v * std::sin(theta_from_normal_deg * std::numbers::pi / 180);
      CHECK(r.cor_normal == doctest::Approx(e).epsilon(2e-3).scale(0));
      const double tangential_impulse = c.shot.mass * (vt - r.rebound_velocity.x());
      const double normal_impulse = c.shot.mass * (1 + r.cor_normal) * vn;
      const bool sliding = std::tan(theta_from_normal_deg * std::numbers::pi / 180) >= 3.5 * mu * (1 + e);
      if (sliding) {
        CHECK(tangential_impulse == doctest::Approx(mu * normal_impulse).epsilon(1e-4).scale(0));
        const double spin_expected = 2.5 * mu * (1 + r.cor_normal) * vn / c.shot.radius;
        const double arm_shortfall = hertz_impact(c.pair, vn).max_overlap / (2 * c.shot.radius);
        CHECK(std::abs(r.rebound_angular_velocity.y()) <= spin_expected * (1 + 1e-6));
        CHECK(std::abs(r.rebound_angular_velocity.y()) > spin_expected * (1 - arm_shortfall));
      } else {  // sticking at the end: the friction impulse stays below its Coulomb bound
        CHECK(tangential_impulse > 0);
        CHECK(tangential_impulse < mu * normal_impulse);
      }
    }
  // Tension allowed: the pull at the end of contact lowers J_n but carries no friction, so
  // J_t = mu * (impulse of the compressive part) is a few percent above mu J_n.
  HertzMindlinExact tension;
  const auto r = impact(c, tension, ResolvedContact{64}, v, 20, 0.4, 0.4, mu);
  const double vn = v * std::sin(20 * std::numbers::pi / 180), vt = v * std::cos(20 * std::numbers::pi / 180);
  const double ratio = (vt - r.rebound_velocity.x()) / (mu * (1 + r.cor_normal) * vn);
  CHECK(ratio > 1.0);
  CHECK(ratio < 1.1);
}

TEST_CASE("Chung & Ooi test 5: sliding spin R w' / (mu v_n) = -5, independent of E, nu, R") {
  const double mu = 0.3, vn = 5.0;
  for (double radius : {10e-6, 1e-3}) {
    auto shot = Body<double>::solid_sphere(radius, 7800.0);
    const auto pair = sphere_wall(steel, radius, shot.mass,
                                  Material<double>(std::numeric_limits<double>::infinity(), 0.3, 1));
    for (double psi : {8.0, 10.0, 20.0}) {
      CAPTURE(radius);
      CAPTURE(psi);
      const double vt = psi * mu * vn, speed = std::hypot(vt, vn);
      const double angle = std::atan2(vn, vt) * 180 / std::numbers::pi;
      const auto r = simulate_impact(HertzMindlinTsuji{},
                                     impact_at_touch(shot, std::optional<Body<double>>{}, pair, speed, angle, 1.0, 1.0, mu),
                                     ResolvedContact{200});
      // spin about -y drives the contact point backwards: sign of the friction-driven spin
      const double spin = -r.rebound_angular_velocity.y() * radius / (mu * vn);
      CHECK(std::abs(spin) == doctest::Approx(5.0).epsilon(5e-3).scale(0));
      CHECK((r.rebound_velocity.x() - r.rebound_angular_velocity.y() * radius) / (mu * vn) ==
            doctest::Approx(psi - 7).epsilon(1e-2).scale(1.0));
    }
  }
}

TEST_CASE("Chung & Ooi test 7: counter-spinning spheres keep zero tangential velocity and spins") {
  const Material<double> al(70e9, 0.3, 2699);
  auto a = Body<double>::solid_sphere(0.1, 2699.0);
  auto b = a;
  const auto pair = sphere_sphere(al, a.radius, a.mass, al, b.radius, b.mass);
  ImpactSetup<double> s;
  s.pair = pair;
  s.friction = 0.4;
  a.position = Vec(0, 0, 0.1);
  b.position = Vec(0, 0, -0.1);
  a.velocity = Vec(0, 0, -0.2);
  b.velocity = Vec(0, 0, 0.2);
  // equal and opposite spins about y: contact points (a at -z, b at +z) move together
  a.angular_velocity = Vec(0, 1.0, 0);
  b.angular_velocity = Vec(0, -1.0, 0);
  s.shot = a;
  s.other = b;
  const auto r = simulate_impact(HertzMindlinTsuji{}, s, ResolvedContact{100});
  CHECK(std::abs(r.rebound_velocity.x()) < 1e-12);
  CHECK(r.rebound_angular_velocity.y() == doctest::Approx(1.0).epsilon(1e-12).scale(0));
}

TEST_CASE("stiff and extreme cases: finite, bounded, or a clear exception") {
  const Material<double> tungsten_carbide(600e9, 0.22, 15600);
  struct Row {
    const char* name;
    Case c;
    double speed, e;
  };
  const Row rows[] = {{"paper shot 300 m/s", paper_shot_on_plane(), 300, 0.4},
                      {"WC shot", paper_shot_on_plane(0.29e-3, tungsten_carbide), 100, 0.4},
                      {"0.1 mm shot", paper_shot_on_plane(0.05e-3), 100, 0.4},
                      {"e = 0.01", paper_shot_on_plane(), 100, 0.01},
                      {"e = 0.999", paper_shot_on_plane(), 100, 0.999},
                      {"shot pair 300 m/s", paper_shot_pair(), 300, 0.5}};
  for (const auto& row : rows) {
    const double radius = row.c.shot.radius;
    const double rayleigh = rayleigh_time_step(
        radius, row.c.shot.mass > 1.5 * sphere_mass(radius, 7800.0) ? tungsten_carbide : steel);
    const double t_el = hertz_contact_duration(row.c.pair, row.speed);
    for (bool no_tension : {false, true})
      for (double fraction : {0.02, 0.1, 0.2, 0.4, 0.6}) {
        CAPTURE(row.name);
        CAPTURE(no_tension);
        CAPTURE(fraction);
        const double dt = fraction * rayleigh;
        HertzExact exact;
        exact.damping.no_tension = no_tension;
        const auto r = impact(row.c, exact, ResolvedContact::for_step(dt, t_el), row.speed, 90, row.e, row.e);
        CHECK(std::isfinite(r.cor_normal));
        // 0.2 % of the CoR asked for; 0.25 % at e = 0.01 and 2 % of Rayleigh (the discrete
        // map's kinks, restitution_map.hpp).
        CHECK(r.cor_normal == doctest::Approx(row.e).epsilon(row.e < 0.05 ? 3e-3 : 2e-3).scale(0));
        CHECK(r.max_overlap < 1.01 * hertz_impact(row.c.pair, row.speed).max_overlap);
        HertzTsuji tsuji;
        tsuji.damping.no_tension = no_tension;
        if (t_el / dt >= minimum_stable_steps_per_contact) {
          const auto f = impact(row.c, tsuji, FixedStep{dt, 0.5}, row.speed, 90, row.e, row.e);
          CHECK(std::isfinite(f.cor_normal));
          CHECK(f.cor_normal > 0);
          CHECK(f.max_overlap < 1.05 * hertz_impact(row.c.pair, row.speed).max_overlap);
        } else {
          CHECK_THROWS_WITH_AS(impact(row.c, tsuji, FixedStep{dt, 0.5}, row.speed, 90, row.e, row.e),
                               doctest::Contains("dt"), peendem::invalid_argument);
        }
      }
  }
}

TEST_CASE("impact setup validation names the parameter") {
  const auto c = paper_shot_on_plane();
  CHECK_THROWS_WITH_AS(impact_at_touch(c.shot, c.other, c.pair, -1.0, 90, 0.4, 0.4, 0),
                       doctest::Contains("velocity"), peendem::invalid_argument);
  CHECK_THROWS_WITH_AS(impact_at_touch(c.shot, c.other, c.pair, 100.0, 0.0, 0.4, 0.4, 0),
                       doctest::Contains("angle"), peendem::invalid_argument);
  CHECK_THROWS_WITH_AS(impact_at_touch(c.shot, c.other, c.pair, 100.0, 90, 1.5, 0.4, 0),
                       doctest::Contains("restitution"), peendem::invalid_argument);
  CHECK_THROWS_WITH_AS(impact_at_touch(c.shot, c.other, c.pair, 100.0, 90, 0.4, 0.4, -0.1),
                       doctest::Contains("friction"), peendem::invalid_argument);
  CHECK_THROWS_WITH_AS(impact(c, HertzExact{}, ResolvedContact{2}, 100.0, 90, 0.4, 0.4),
                       doctest::Contains("steps_per_contact"), peendem::invalid_argument);
}

TEST_CASE("samples between contact steps lie on the Hertz trajectory and leave the contact as it is") {
  // The samples are what a host solver sees at its own step boundaries during a resolved
  // contact: each must be the contact's state at its time, and taking them must not disturb
  // the contact.
  for (const auto& c : {paper_shot_on_plane(), paper_shot_pair()}) {
    const bool pair = c.other.has_value();
    CAPTURE(pair);
    const double v = 50;
    const auto setup = impact_at_touch(c.shot, c.other, c.pair, v, 90, 1, 1, 0);
    const auto hz = hertz_impact(c.pair, v);
    const double first = 0.11 * hz.contact_duration, interval = hz.contact_duration / 7.3;
    std::vector<std::pair<Body<double>, std::optional<Body<double>>>> samples;
    const auto r = simulate_impact(HertzElastic{}, setup, ResolvedContact{64}, first, interval,
                                   [&](const Body<double>& a, const std::optional<Body<double>>& b) {
                                     samples.emplace_back(a, b);
                                   });
    const auto undisturbed = simulate_impact(HertzElastic{}, setup, ResolvedContact{64});
    CHECK(r.shot_after.position == undisturbed.shot_after.position);
    CHECK(r.shot_after.velocity == undisturbed.shot_after.velocity);
    CHECK(r.elapsed == undisturbed.elapsed);
    // One sample per interval tick before the contact's end.
    CHECK(samples.size() == std::size_t(std::ceil((r.elapsed - first) / interval)));
    REQUIRE(samples.size() >= 7);

    const double k = hertz_stiffness(c.pair), m = c.pair.effective_mass;
    for (std::size_t j = 0; j < samples.size(); ++j) {
      CAPTURE(j);
      const auto& [a, b] = samples[j];
      REQUIRE(b.has_value() == pair);
      // The line of centres is z: the overlap and its rate from the bodies.
      const double overlap = pair ? 2 * c.shot.radius - (a.position - b->position).norm()
                                  : c.shot.radius - a.position.z();
      const double rate = pair ? b->velocity.z() - a.velocity.z() : -a.velocity.z();
      const auto [d, d_rate] = hertz_overlap_at(first + double(j) * interval, k, m, v);
      CHECK(std::abs(overlap - d) < 1e-3 * hz.max_overlap);
      CHECK(std::abs(rate - d_rate) < 1e-3 * v);
      if (pair) {  // momentum: each kick gives the two bodies opposite impulses
        const Vec p = a.mass * a.velocity + b->mass * b->velocity;
        CHECK(p.norm() < 1e-12 * c.shot.mass * v);
      }
    }
  }
}

TEST_CASE("gravity during a contact: the bodies gain g t, and a frictionless wall adds no more") {
  // Kick-drift-kick integrates a uniform acceleration exactly: with g in the wall's plane and no
  // friction, the tangential motion is g's alone (v = g t, x = g t^2 / 2 after the touch) and
  // the normal rebound is the one without gravity. Between two spheres g moves both alike and
  // leaves the relative motion (and the CoR) as it is.
  const double v = 60, e = 0.4;
  const Vec g(3000, -2000, 0);  // m/s^2, large enough to show above the rounding
  for (const auto& c : {paper_shot_on_plane(), paper_shot_pair()}) {
    const bool pair = c.other.has_value();
    CAPTURE(pair);
    auto setup = impact_at_touch(c.shot, c.other, c.pair, v, 90, e, 1, 0);
    const auto without = simulate_impact(HertzExact{}, setup, ResolvedContact{64});
    setup.gravity = g;
    const auto with = simulate_impact(HertzExact{}, setup, ResolvedContact{64});
    REQUIRE(with.elapsed == without.elapsed);
    const double t = with.elapsed;
    const Vec gained = with.shot_after.velocity - without.shot_after.velocity;
    CHECK((gained - g * t).norm() < 1e-9 * g.norm() * t);
    const Vec moved = with.shot_after.position - without.shot_after.position;
    CHECK((moved - 0.5 * g * t * t).norm() < 1e-9 * g.norm() * t * t);
    CHECK(with.cor_normal == doctest::Approx(without.cor_normal).epsilon(1e-9));
    if (pair) {
      const Vec other_gained = with.other_after->velocity - without.other_after->velocity;
      CHECK((other_gained - g * t).norm() < 1e-9 * g.norm() * t);
    }
    // A NaN in g is not "no gravity": the contact stops with a diagnostic.
    setup.gravity = Vec(0, std::numeric_limits<double>::quiet_NaN(), 0);
    CHECK_THROWS_AS(simulate_impact(HertzExact{}, setup, ResolvedContact{64}), simulation_error);
  }
}
