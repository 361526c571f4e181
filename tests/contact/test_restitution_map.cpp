// The alpha -> e map: continuous limit against validation.md (Tsuji recipe with and without
// tension), against an independent fine integration, and its inverse; the continuous-time
// rebound against closed forms (linear law) and the elastic Hertz duration.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "peendem/contact/damping.hpp"
#include "peendem/contact/normal.hpp"

using namespace peendem;

namespace {
// Independent check: classic RK4 on D'' = -(D^1.5 + alpha D^0.25 D'), tiny fixed step; the
// largest force at a step into *peak_force if given.
double rk4_rebound(double alpha, bool no_tension, double* peak_force = nullptr) {
  auto acc = [&](double d, double v) {
    if (d <= 0) return 0.0;
    double f = d * std::sqrt(d) + alpha * std::sqrt(std::sqrt(d)) * v;
    return (no_tension && f < 0) ? 0.0 : -f;
  };
  const double h = 2e-5;
  double d = 0, v = 1;
  for (int i = 0; i < 2000000; ++i) {
    const double k1d = v, k1v = acc(d, v);
    const double k2d = v + 0.5 * h * k1v, k2v = acc(d + 0.5 * h * k1d, v + 0.5 * h * k1v);
    const double k3d = v + 0.5 * h * k2v, k3v = acc(d + 0.5 * h * k2d, v + 0.5 * h * k2v);
    const double k4d = v + h * k3v, k4v = acc(d + h * k3d, v + h * k3v);
    d += h / 6 * (k1d + 2 * k2d + 2 * k3d + k4d);
    v += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (peak_force) *peak_force = std::max(*peak_force, -acc(d, v));
    if (v < 0 && (d <= 0 || (no_tension && acc(d, v) >= 0))) break;
  }
  return -v;
}
}  // namespace

TEST_CASE("continuous rebound: the linear law's closed forms, with and without tension") {
  // D'' + alpha D' + D = 0, D(0) = 0, D'(0) = 1: D = exp(-zeta t) sin(w t) / w with
  // zeta = alpha / 2, w = sqrt(1 - zeta^2). With tension the contact ends at D = 0, w t = pi;
  // without, where the force D + alpha D' vanishes: tan(w t) = -2 zeta w / (1 - 2 zeta^2).
  for (double alpha : {0.0, 0.5, 1.0, 1.9}) {
    CAPTURE(alpha);
    const double zeta = alpha / 2, w = std::sqrt(1 - zeta * zeta);
    double duration = 0;
    const double with_tension = continuous_rebound<LinearNormal>(alpha, false, &duration);
    CHECK(with_tension == doctest::Approx(std::exp(-std::numbers::pi * zeta / w)).epsilon(1e-6).scale(0));
    // The end's time is ill-conditioned where the rebound is slow (7e-5 at alpha = 1.9).
    CHECK(duration == doctest::Approx(std::numbers::pi / w).epsilon(1e-6).scale(0));
    const double wt = std::numbers::pi + std::atan2(-2 * zeta * w, 1 - 2 * zeta * zeta);
    const double rebound = -std::exp(-zeta * wt / w) * (std::cos(wt) - zeta * std::sin(wt) / w);
    CHECK(continuous_rebound<LinearNormal>(alpha, true, &duration) ==
          doctest::Approx(rebound).epsilon(1e-9).scale(0));
    CHECK(duration == doctest::Approx(wt / w).epsilon(1e-6).scale(0));
  }
}

TEST_CASE("continuous rebound: Hertz, elastic duration and an independent fine RK4") {
  double duration = 0;
  CHECK(continuous_rebound<HertzNormal>(0.0, false, &duration) == doctest::Approx(1.0).epsilon(1e-9).scale(0));
  CHECK(duration == doctest::Approx(HertzNormal::elastic_duration_in_time_scales).epsilon(1e-9).scale(0));
  for (bool no_tension : {false, true})
    for (double alpha : {0.05, 0.3, 0.8, 1.5}) {
      CAPTURE(no_tension);
      CAPTURE(alpha);
      // The reference's own error (its end falls on a step of 2e-5) is below 4e-7 here.
      CHECK(continuous_rebound<HertzNormal>(alpha, no_tension) ==
            doctest::Approx(rk4_rebound(alpha, no_tension)).epsilon(1e-6).scale(0));
    }
  // Damping that holds the bodies: no rebound to speak of.
  CHECK(continuous_rebound<HertzNormal>(4.0, false) < 1e-6);
}

TEST_CASE("continuous impact: the peak force against closed forms and a fine RK4") {
  // Elastic Hertz: D_max = (5/4)^(2/5), so F_max = D_max^(3/2) = (5/4)^(3/5).
  CHECK(continuous_impact<HertzNormal>(0.0, false).peak_force ==
        doctest::Approx(std::pow(1.25, 0.6)).epsilon(1e-9).scale(0));
  // Linear law with tension: F = D + alpha D' on the closed-form D(t), sampled finely.
  for (double alpha : {0.5, 1.0}) {
    CAPTURE(alpha);
    const double zeta = alpha / 2, w = std::sqrt(1 - zeta * zeta);
    double peak = 0;
    for (int k = 0; k <= 200000; ++k) {
      const double t = std::numbers::pi / w * k / 200000, decay = std::exp(-zeta * t);
      const double d = decay * std::sin(w * t) / w;
      const double v = decay * (std::cos(w * t) - zeta * std::sin(w * t) / w);
      peak = std::max(peak, d + alpha * v);
    }
    CHECK(continuous_impact<LinearNormal>(alpha, false).peak_force ==
          doctest::Approx(peak).epsilon(1e-9).scale(0));
  }
  for (bool no_tension : {false, true})
    for (double alpha : {0.3, 0.8, 1.5}) {
      CAPTURE(no_tension);
      CAPTURE(alpha);
      double peak = 0;
      (void)rk4_rebound(alpha, no_tension, &peak);
      CHECK(continuous_impact<HertzNormal>(alpha, no_tension).peak_force ==
            doctest::Approx(peak).epsilon(1e-6).scale(0));
    }
}

TEST_CASE("continuous map: the impact's peak force and duration between its nodes") {
  for (bool no_tension : {false, true}) {
    const auto& map = RestitutionMap::cached<HertzNormal>(no_tension, 0);
    REQUIRE(map.has_impact_shape());
    for (double alpha : {0.0123, 0.2, 0.6261, 1.0, 1.7}) {
      CAPTURE(no_tension);
      CAPTURE(alpha);
      const ContinuousImpact direct = continuous_impact<HertzNormal>(alpha, no_tension);
      CHECK(map.peak_force_at(alpha) == doctest::Approx(direct.peak_force).epsilon(1e-5).scale(0));
      // Without tension the end moves as alpha^(4/5) near zero: ~1e-3 there, below elsewhere.
      CHECK(map.duration_at(alpha) ==
            doctest::Approx(direct.duration).epsilon(no_tension && alpha < 0.1 ? 2e-3 : 1e-5).scale(0));
    }
    CHECK(std::isnan(map.peak_force_at(-0.1)));
  }
  CHECK_FALSE(RestitutionMap::cached<HertzNormal>(false, 64).has_impact_shape());
  CHECK(std::isnan(RestitutionMap::cached<HertzNormal>(false, 64).peak_force_at(0.5)));
}

TEST_CASE("Tsuji's recipe in continuous time reproduces validation.md's table") {
  // prescribed e -> achieved with tension allowed, achieved with force kept >= 0
  struct Row {
    double e, tension, no_tension;
  };
  const Row rows[] = {{0.1, 0.100, 0.253}, {0.2, 0.200, 0.325}, {0.3, 0.300, 0.397},
                      {0.4, 0.400, 0.472}, {0.5, 0.500, 0.550}, {0.7, 0.700, 0.718},
                      {0.9, 0.900, 0.902}};
  const auto& with_tension = RestitutionMap::cached<HertzNormal>(false, 0);
  const auto& without = RestitutionMap::cached<HertzNormal>(true, 0);
  for (const auto& row : rows) {
    CAPTURE(row.e);
    const double alpha = TsujiDamping{}.alpha<HertzNormal>(row.e);
    CHECK(with_tension.restitution(alpha) == doctest::Approx(row.tension).epsilon(2e-3).scale(0));
    CHECK(without.restitution(alpha) == doctest::Approx(row.no_tension).epsilon(2e-3).scale(0));
  }
}

TEST_CASE("continuous map agrees with an independent RK4 integration") {
  for (bool no_tension : {false, true}) {
    const auto& map = RestitutionMap::cached<HertzNormal>(no_tension, 0);
    for (double alpha : {0.05, 0.3, 0.8, 1.5, 4.0}) {
      CAPTURE(no_tension);
      CAPTURE(alpha);
      const double reference = rk4_rebound(alpha, no_tension);
      // Below the useful range (and the reference, capped at t = 40, has not ended there).
      if (reference < RestitutionMap::smallest_restitution) continue;
      CHECK(map.restitution(alpha) == doctest::Approx(reference).epsilon(1e-3).scale(0));
    }
  }
}

TEST_CASE("inverse map: the alpha it returns delivers the CoR asked for") {
  for (bool no_tension : {false, true})
    for (int steps : {0, 13, 32, 100}) {
      const auto& map = RestitutionMap::cached<HertzNormal>(no_tension, steps);
      for (double e : {0.01, 0.05, 0.1, 0.2, 0.396, 0.5, 0.763, 0.9, 0.99, 0.999}) {
        CAPTURE(no_tension);
        CAPTURE(steps);
        CAPTURE(e);
        if (steps == 13 && e < map.min_restitution()) {  // too coarse to damp that much
          CHECK_THROWS_AS((void)map.alpha(e), peendem::invalid_argument);
          continue;
        }
        const double alpha = map.alpha(e);
        const double delivered = steps > 0
                                     ? dimensionless_rebound<HertzNormal>(alpha, no_tension, steps)
                                     : continuous_rebound<HertzNormal>(alpha, no_tension);
        // Continuous time: the table's interpolation, at most 6.4e-5 over e in [0.005, 1). A
        // discrete scheme's e(alpha) has kinks where the step that ends the contact changes:
        // up to 8.7e-4 here (100 steps, e = 0.1), 2.9e-4 at 13 steps and e = 0.999.
        CHECK(delivered == doctest::Approx(e).epsilon(steps > 0 ? 1e-3 : 1e-4).scale(0));
      }
    }
}

TEST_CASE("linear law: map with tension equals the closed form e = exp(-pi zeta / sqrt(1-zeta^2))") {
  const auto& map = RestitutionMap::cached<LinearNormal>(false, 0);
  for (double e : {0.1, 0.4, 0.8}) {
    const double alpha = map.alpha(e);  // alpha = 2 zeta
    const double zeta = alpha / 2;
    CHECK(std::exp(-std::numbers::pi * zeta / std::sqrt(1 - zeta * zeta)) ==
          doctest::Approx(e).epsilon(1e-5).scale(0));
  }
}

TEST_CASE("restitution outside (0, 1] or below the map's reach is rejected by name") {
  const ExactRestitution exact;
  CHECK_THROWS_WITH_AS(exact.alpha<HertzNormal>(0.0), doctest::Contains("restitution"),
                       peendem::invalid_argument);
  CHECK_THROWS_WITH_AS(exact.alpha<HertzNormal>(1.2), doctest::Contains("(0, 1]"),
                       peendem::invalid_argument);
  CHECK_THROWS_AS(exact.alpha<HertzNormal>(1e-5, 32), peendem::invalid_argument);
  CHECK_THROWS_AS(TsujiDamping{}.alpha<HertzNormal>(-0.1), peendem::invalid_argument);
  CHECK(exact.alpha<HertzNormal>(1.0) == doctest::Approx(0.0));
}

TEST_CASE("a map computes the nodes its queries need, and answers alike in any order") {
  for (int steps : {0, 64}) {
    CAPTURE(steps);
    // Every node: all the coarse nodes first (each interval then sees both neighbours as it is
    // computed), then the whole range of alpha read.
    const auto whole = RestitutionMap::create<HertzNormal>(false, steps);
    (void)whole->min_restitution();
    for (double alpha = 0; alpha < 70; alpha += 1e-3) (void)whole->restitution(alpha);
    const long all_nodes = whole->impacts_computed();
    const auto one = RestitutionMap::create<HertzNormal>(false, steps);
    CHECK(one->impacts_computed() == 0);
    (void)one->alpha(0.4);
    CHECK(one->impacts_computed() * 5 < all_nodes);  // 19 of 186, 80 of 992 (2026-12-25)

    // A fresh map's first answer has the bits of the whole map's, wherever it falls.
    for (double e = 0.98; e > 0.01; e *= 0.9) {
      CAPTURE(e);
      const double alpha = RestitutionMap::create<HertzNormal>(false, steps)->alpha(e);
      CHECK(alpha == whole->alpha(e));
      if (steps == 0) {
        CHECK(RestitutionMap::create<HertzNormal>(false, 0)->peak_force_at(alpha) ==
              whole->peak_force_at(alpha));
        CHECK(RestitutionMap::create<HertzNormal>(false, 0)->duration_at(alpha) ==
              whole->duration_at(alpha));
      }
      CHECK(RestitutionMap::create<HertzNormal>(false, steps)->restitution(alpha) ==
            whole->restitution(alpha));
    }
  }
}
