// CircularNozzle: emission statistics against the mass flow rate, exit-disc and cone sampling,
// overlap-free placement, determinism, and the aim geometry against closed forms.
#include <doctest/doctest.h>

#include "support/invalid_argument.hpp"

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "peendem/emit/circular_nozzle.hpp"

using peendem::CircularNozzle;
using peendem::CircularNozzleParameters;
using peendem::EmissionTiming;
using Vec = Eigen::Vector3d;

namespace {

// One emitted shot, with its state carried back to its emission time (no gravity in these tests).
struct Emitted {
  double time;
  Vec position, velocity;
};

template <class T>
std::vector<Emitted> run(CircularNozzle<T>& nozzle, double until, double step) {
  std::vector<Emitted> out;
  double t = 0.0;
  for (int i = 1; t < until; ++i) {
    t = std::min(until, i * step);
    nozzle.emit_until(T(t), [&](const peendem::ParticleInit<T>& p, T emission_time) {
      const Vec v = p.velocity.template cast<double>();
      const Vec x = p.position.template cast<double>() - (t - double(emission_time)) * v;
      out.push_back({double(emission_time), x, v});
    });
  }
  return out;
}

// Rate from the scene's closed form: m_dot / (rho pi/6 d^3).
double paper_rate() { return (9.25 / 60.0) / (7800.0 * std::numbers::pi / 6.0 * std::pow(0.58e-3, 3)); }

using peendem_test::message_of;

}  // namespace

TEST_CASE_TEMPLATE("Poisson emission count follows the mass flow rate", T, double, float) {
  auto p = peendem::paper_nozzle_parameters<T>();
  p.seed = 7;
  CircularNozzle<T> nozzle(p);
  CHECK(double(nozzle.emission_rate()) == doctest::Approx(paper_rate()).epsilon(1e-5).scale(0));
  const double duration = 0.1;
  const auto shots = run(nozzle, duration, 1e-4);
  const double expected = paper_rate() * duration;  // ~19350
  CAPTURE(expected);
  CHECK(std::abs(double(shots.size()) - expected) < 4.0 * std::sqrt(expected));
  CHECK(nozzle.shots_emitted() == shots.size());
  CHECK(nozzle.deferred_placements() == 0);
  // Exponential gaps: mean 1/rate and coefficient of variation 1 (standard error ~1/sqrt(N)).
  double sum = 0, sum2 = 0;
  for (std::size_t i = 1; i < shots.size(); ++i) {
    const double gap = shots[i].time - shots[i - 1].time;
    CHECK_MESSAGE(gap >= 0.0, "emission times must not decrease");
    sum += gap;
    sum2 += gap * gap;
  }
  const double n = double(shots.size() - 1), mean = sum / n;
  const double cv = std::sqrt(sum2 / n - mean * mean) / mean;
  CHECK(mean * paper_rate() == doctest::Approx(1.0).epsilon(4.0 / std::sqrt(n)).scale(0));
  CHECK(cv == doctest::Approx(1.0).epsilon(0.05).scale(0));
}

TEST_CASE_TEMPLATE("regular emission gives the exact count and times", T, double, float) {
  auto p = peendem::paper_nozzle_parameters<T>(T(75));
  p.timing = EmissionTiming::regular;
  p.start_time = T(1e-3);
  CircularNozzle<T> nozzle(p);
  const double rate = double(nozzle.emission_rate());
  const double until = 1e-3 + 0.012345;
  const auto shots = run(nozzle, until, 3.3e-5);
  CHECK(nozzle.deferred_placements() == 0);
  CHECK(shots.size() == static_cast<std::size_t>(std::floor(0.012345 * rate)));
  const double tol = std::is_same_v<T, float> ? 1e-9 : 1e-15;
  for (std::size_t k = 0; k < shots.size(); ++k)
    REQUIRE(shots[k].time == doctest::Approx(1e-3 + double(k + 1) / rate).epsilon(tol));  // s, absolute
}

TEST_CASE("emitted centres are uniform in the exit disc, directions in the cone") {
  auto p = peendem::paper_nozzle_parameters<double>(100.0, 45.0);
  p.divergence_half_angle = 10.0;
  p.seed = 3;
  CircularNozzle<double> nozzle(p);
  const Vec exit = nozzle.exit_point(), axis = nozzle.axis();
  const double rho = 4e-3 - 0.29e-3;
  CHECK(nozzle.exit_disc_radius() == doctest::Approx(rho));
  const auto shots = run(nozzle, 0.02, 2e-5);
  REQUIRE(shots.size() > 3000);
  const double cos_beta = std::cos(10.0 * std::numbers::pi / 180.0);
  std::size_t inner_half_area = 0, inner_half_solid_angle = 0;
  Vec direction_sum = Vec::Zero();
  for (const auto& s : shots) {
    const Vec r = s.position - exit;
    CHECK(std::abs(r.dot(axis)) < 1e-12);  // in the exit plane
    const double radial = (r - r.dot(axis) * axis).norm();
    CHECK(radial <= rho * (1 + 1e-12));
    if (radial < rho / std::sqrt(2.0)) ++inner_half_area;
    const Vec d = s.velocity.normalized();
    CHECK(s.velocity.norm() == doctest::Approx(100.0).epsilon(1e-12).scale(0));
    CHECK(d.dot(axis) >= cos_beta - 1e-12);
    if (d.dot(axis) > 0.5 * (1 + cos_beta)) ++inner_half_solid_angle;
    direction_sum += d;
  }
  // Half the disc's area lies inside rho/sqrt(2); half the cone's solid angle inside
  // cos(alpha) = (1 + cos(beta))/2. Binomial 4-sigma bounds.
  const double n = double(shots.size()), sigma = std::sqrt(n * 0.25);
  CHECK(std::abs(double(inner_half_area) - 0.5 * n) < 4 * sigma);
  CHECK(std::abs(double(inner_half_solid_angle) - 0.5 * n) < 4 * sigma);
  // Mean direction: along the axis, with mean cos(alpha) = (1 + cos(beta))/2.
  const Vec mean = direction_sum / n;
  CHECK(mean.dot(axis) == doctest::Approx(0.5 * (1 + cos_beta)).epsilon(1e-4));
  const double transverse = (mean - mean.dot(axis) * axis).norm();
  CHECK(transverse < 4 * std::sin(10.0 * std::numbers::pi / 180.0) / std::sqrt(n));
}

TEST_CASE("speed spread: truncated normal around the mean speed") {
  auto p = peendem::paper_nozzle_parameters<double>(80.0);
  p.speed_spread = 0.1;
  CircularNozzle<double> nozzle(p);
  const auto shots = run(nozzle, 0.02, 1e-4);
  double sum = 0, sum2 = 0;
  for (const auto& s : shots) {
    const double v = s.velocity.norm();
    CHECK(v >= 80.0 * (1 - 0.3) - 1e-9);
    CHECK(v <= 80.0 * (1 + 0.3) + 1e-9);
    CHECK(s.velocity.normalized().dot(nozzle.axis()) == doctest::Approx(1.0));
    sum += v;
    sum2 += v * v;
  }
  const double n = double(shots.size()), mean = sum / n;
  const double sd = std::sqrt(sum2 / n - mean * mean);
  // Std dev of a standard normal truncated at +-3: sqrt(1 - 6 phi(3) / (2 Phi(3) - 1)).
  const double phi3 = std::exp(-4.5) / std::sqrt(2 * std::numbers::pi);
  const double truncated_sd = std::sqrt(1 - 6 * phi3 / std::erf(3 / std::sqrt(2.0)));
  CHECK(std::abs(mean - 80.0) < 4 * 8.0 / std::sqrt(n));
  CHECK(sd == doctest::Approx(8.0 * truncated_sd).epsilon(0.04).scale(0));
}

TEST_CASE("no two shots overlap at emission, even in a congested nozzle") {
  auto p = peendem::paper_nozzle_parameters<double>(20.0);
  p.inner_diameter = 3e-3;
  p.mass_flow_rate = 0.1;  // ~1.3e5 shots/s at 20 m/s through a 3 mm bore: crowded
  p.divergence_half_angle = 5.0;
  p.seed = 11;
  CircularNozzle<double> nozzle(p);
  const auto shots = run(nozzle, 0.01, 1e-5);
  REQUIRE(shots.size() > 500);
  CHECK(nozzle.deferred_placements() > 0);  // the case exercises the deferral
  const double diameter = 0.58e-3;
  std::size_t pairs_checked = 0;
  for (std::size_t j = 0; j < shots.size(); ++j)
    for (std::size_t i = 0; i < j; ++i) {
      const double flight = shots[j].time - shots[i].time;
      REQUIRE(flight >= 0.0);
      const Vec xi = shots[i].position + flight * shots[i].velocity;
      // Brute force: every earlier shot, advanced to shot j's emission, is at least one
      // diameter away (1e-12 m of round-off from carrying positions back and forth).
      REQUIRE((xi - shots[j].position).norm() >= diameter - 1e-12);
      ++pairs_checked;
    }
  CHECK(pairs_checked > 100000);
}

TEST_CASE("same seed, same shots; other seed, other shots; time splitting does not matter") {
  auto p = peendem::paper_nozzle_parameters<double>(100.0, 62.5);
  p.divergence_half_angle = 3.0;
  p.speed_spread = 0.05;
  p.seed = 42;
  CircularNozzle<double> a(p), b(p);
  const auto shots_a = run(a, 2e-3, 1e-3);
  const auto shots_b = run(b, 2e-3, 7.3e-6);  // many more, uneven steps
  REQUIRE(shots_a.size() == shots_b.size());
  REQUIRE(shots_a.size() > 100);
  for (std::size_t i = 0; i < shots_a.size(); ++i) {
    REQUIRE(shots_a[i].time == shots_b[i].time);
    REQUIRE((shots_a[i].position - shots_b[i].position).norm() < 1e-15);
    REQUIRE((shots_a[i].velocity - shots_b[i].velocity).norm() < 1e-12);
  }
  p.seed = 43;
  CircularNozzle<double> c(p);
  const auto shots_c = run(c, 2e-3, 1e-3);
  std::size_t same_times = 0;
  for (std::size_t i = 0; i < std::min(shots_a.size(), shots_c.size()); ++i)
    same_times += shots_a[i].time == shots_c[i].time;
  CHECK(same_times == 0);
}

TEST_CASE_TEMPLATE("aim geometry: a shot along the axis reaches the target point", T, double,
                   float) {
  const double tol = std::is_same_v<T, float> ? 2e-6 : 1e-12;
  struct Row {
    double angle, distance;
    Vec target;
  };
  const Row rows[] = {{35, 20e-3, Vec(0, 0, 0)},
                      {45, 5e-3, Vec(1e-3, -2e-3, 0)},
                      {62.5, 40e-3, Vec(0, 0, 0)},
                      {90, 20e-3, Vec(3e-3, 0, 0)}};
  for (const auto& row : rows) {
    CAPTURE(row.angle);
    auto p = peendem::paper_nozzle_parameters<T>(T(100), T(row.angle));
    p.distance = T(row.distance);
    p.target_point = row.target.template cast<T>();
    p.inner_diameter = T(0.58e-3 * (1 + 1e-6));  // a bore one shot wide: no lateral offset
    p.timing = EmissionTiming::regular;
    CircularNozzle<T> nozzle(p);
    const double th = row.angle * std::numbers::pi / 180.0;
    const Vec axis(std::cos(th), 0, -std::sin(th));
    const Vec exit = row.target - row.distance * axis;
    CHECK((nozzle.axis().template cast<double>() - axis).norm() < tol);
    CHECK((nozzle.exit_point().template cast<double>() - exit).norm() < tol);
    CHECK(double(nozzle.exit_point()[2]) == doctest::Approx(row.distance * std::sin(th)));
    // First shot leaves at 1/rate; ask for it after its flight time d/v.
    const double first = 1.0 / double(nozzle.emission_rate());
    Vec landed = Vec::Constant(std::numeric_limits<double>::quiet_NaN());
    nozzle.emit_until(T(first + row.distance / 100.0), [&](const auto& init, T) {
      if (landed.hasNaN()) landed = init.position.template cast<double>();
    });
    CHECK((landed - row.target).norm() < 1e-9 + 10 * tol);
  }
}

TEST_CASE("aim geometry: tilted target plane and explicit exit point with axis") {
  // Target plane normal +y, shots travelling toward +x at 30 deg to the plane.
  auto p = peendem::paper_nozzle_parameters<double>(100.0, 30.0);
  p.target_normal = Vec(0, 2, 0);  // any length
  CircularNozzle<double> tilted(p);
  const double th = 30.0 * std::numbers::pi / 180.0;
  CHECK((tilted.axis() - Vec(std::cos(th), -std::sin(th), 0)).norm() < 1e-15);
  CHECK((tilted.exit_point() - 20e-3 * Vec(-std::cos(th), std::sin(th), 0)).norm() < 1e-15);

  auto q = peendem::paper_nozzle_parameters<double>();
  q.distance = q.angle_of_attack = std::numeric_limits<double>::quiet_NaN();
  q.exit_point = Vec(1e-3, 2e-3, 10e-3);
  q.axis = Vec(1, 0, -2);
  CircularNozzle<double> explicit_nozzle(q);
  CHECK((explicit_nozzle.exit_point() - *q.exit_point).norm() == 0.0);
  CHECK((explicit_nozzle.axis() - Vec(1, 0, -2).normalized()).norm() < 1e-15);
  const auto shots = run(explicit_nozzle, 1e-4, 1e-4);
  for (const auto& s : shots) {
    CHECK(std::abs((s.position - *q.exit_point).dot(explicit_nozzle.axis())) < 1e-15);
    CHECK(s.velocity.normalized().dot(explicit_nozzle.axis()) == doctest::Approx(1.0));
  }
}

TEST_CASE("nozzle validation names the parameter") {
  using P = CircularNozzleParameters<double>;
  struct Row {
    const char* parameter;
    void (*edit)(P&);
  };
  const Row rows[] = {
      {"inner_diameter", [](P& p) { p.inner_diameter = 0; }},
      {"inner_diameter", [](P& p) { p.inner_diameter = std::numeric_limits<double>::quiet_NaN(); }},
      {"inner_diameter", [](P& p) { p.inner_diameter = 0.58e-3; }},  // not wider than a shot
      {"shot_radius", [](P& p) { p.shot_radius = -1; }},
      {"shot_density", [](P& p) { p.shot_density = 0; }},
      {"mass_flow_rate", [](P& p) { p.mass_flow_rate = 0; }},
      {"speed", [](P& p) { p.speed = -100; }},
      {"distance", [](P& p) { p.distance = 0; }},
      {"angle_of_attack", [](P& p) { p.angle_of_attack = 0; }},
      {"angle_of_attack", [](P& p) { p.angle_of_attack = 90.5; }},
      {"angle_of_attack", [](P& p) { p.angle_of_attack = -30; }},
      {"divergence_half_angle", [](P& p) { p.divergence_half_angle = 90; }},
      {"divergence_half_angle", [](P& p) { p.divergence_half_angle = -1; }},
      {"speed_spread", [](P& p) { p.speed_spread = 1; }},
      {"speed_spread", [](P& p) { p.speed_spread = -0.1; }},
      {"target_normal", [](P& p) { p.target_normal = Vec::Zero(); }},
      {"azimuth_direction",
       [](P& p) {
         p.angle_of_attack = 45;  // at 90 deg the azimuth is not needed
         p.azimuth_direction = Vec(0, 0, 1);
       }},
      {"placement_tries", [](P& p) { p.placement_tries = 0; }},
      {"exit_point", [](P& p) { p.exit_point = Vec(0, 0, 1e-2); p.axis = Vec(0, 0, -1); }},
      {"axis",
       [](P& p) {
         p.distance = p.angle_of_attack = std::numeric_limits<double>::quiet_NaN();
         p.exit_point = Vec(0, 0, 1e-2);
         p.axis = Vec(1, 0, 0.1);  // away from the plane
       }},
      {"exit_point",
       [](P& p) {
         p.distance = p.angle_of_attack = std::numeric_limits<double>::quiet_NaN();
         p.exit_point = Vec(0, 0, -1e-2);  // below the target surface
         p.axis = Vec(0, 0, -1);
       }},
      {"axis",
       [](P& p) {
         p.distance = p.angle_of_attack = std::numeric_limits<double>::quiet_NaN();
         p.exit_point = Vec(0, 0, 1e-2);
       }},
  };
  for (const auto& row : rows) {
    const std::string expected = row.parameter;
    CAPTURE(expected);
    auto p = peendem::paper_nozzle_parameters<double>();
    row.edit(p);
    std::string parameter;
    try {
      CircularNozzle<double> n(p);
    } catch (const peendem::invalid_argument& e) {
      parameter = e.parameter();
      CHECK(std::string(e.what()).find(row.parameter) != std::string::npos);
    }
    CHECK(parameter == row.parameter);
  }
  // A parameter left unset (NaN) is named too.
  P unset;
  CHECK(message_of([&] { CircularNozzle<double> n(unset); }).find("inner_diameter") !=
        std::string::npos);
  CHECK(message_of([] {
          auto p = peendem::paper_nozzle_parameters<double>(100.0, 95.0);
          CircularNozzle<double> n(p);
        }).find("(0, 90]") != std::string::npos);
}
