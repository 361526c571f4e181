// integrate/multi_rate.hpp: the free-flight bounds behind multi-rate stepping and its ballistic
// jumps, against closed forms and against the paths they bound, sampled densely.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <random>

#include "peendem/integrate/multi_rate.hpp"

using peendem::ballistic_advance;
using peendem::reach_bound;
using peendem::time_to_close;
using peendem::touch_time;
using V3 = Eigen::Vector3d;

namespace {
constexpr double inf = std::numeric_limits<double>::infinity();
}  // namespace

TEST_CASE("ballistic_advance is exact free flight and returns the work of gravity per mass") {
  V3 x(1e-3, -2e-3, 5e-3), v(30, -40, 10);
  const V3 g(0, 0, -9.81), x0 = x, v0 = v;
  const double h = 2e-6;
  const double work = ballistic_advance(x, v, g, h);
  CHECK((x - (x0 + h * v0 + 0.5 * h * h * g)).norm() <= 1e-18);
  CHECK((v - (v0 + h * g)).norm() <= 1e-15);
  CHECK(work == doctest::Approx(0.5 * (v.squaredNorm() - v0.squaredNorm())).epsilon(1e-9).scale(0));
  CHECK(reach_bound(100.0, 9.81, h, 1e-6) == doctest::Approx(100 * h + 0.5 * 9.81 * h * h + 1e-6));
}

TEST_CASE("time_to_close: closed forms, and never after the bounded gap closes") {
  // No gravity: gap / speed once the margin is taken off; receding or still: never.
  CHECK(time_to_close(1e-3, 100.0, 0.0, 1e-5) == doctest::Approx((1e-3 - 1e-5) / 100));
  CHECK(time_to_close(1e-3, -100.0, 0.0, 1e-5) == inf);
  CHECK(time_to_close(1e-3, 0.0, 0.0, 1e-5) == inf);
  // Falling from rest: sqrt(2 gap / g); thrown up at u: (u + sqrt(u^2 + 2 g gap)) / g.
  CHECK(time_to_close(0.1, 0.0, 9.81, 0.0) == doctest::Approx(std::sqrt(2 * 0.1 / 9.81)));
  CHECK(time_to_close(0.1, -3.0, 9.81, 0.0) ==
        doctest::Approx((3 + std::sqrt(9 + 2 * 9.81 * 0.1)) / 9.81));
  // A receding gap within the margin is still open: no margin applies to it.
  CHECK(time_to_close(1e-6, -40.0, 0.0, 1e-5) == inf);
  // Touching, closed or NaN: no time at all.
  CHECK(time_to_close(0.0, 100.0, 0.0, 0.0) == 0);
  CHECK(time_to_close(-1e-6, -100.0, 0.0, 0.0) == 0);
  CHECK(time_to_close(5e-6, 100.0, 0.0, 1e-5) == 0);
  CHECK(time_to_close(std::nan(""), 100.0, 0.0, 0.0) == 0);

  // Random gaps, speeds and accelerations: the bounded gap is still open just before.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> gap(1e-6, 1e-2), speed(-150, 150), g(0, 50);
  for (int k = 0; k < 2000; ++k) {
    const double c = gap(rng), b = speed(rng), a = g(rng);
    const double t = time_to_close(c, b, a, 0.0);
    REQUIRE(t > 0);
    if (t == inf) {
      CHECK(a == 0);
      CHECK(b <= 0);
      continue;
    }
    const auto bounded = [&](double s) { return c - b * s - 0.5 * a * s * s; };
    CHECK(bounded(t * (1 - 1e-9)) > 0);
    CHECK(std::abs(bounded(t)) <= 1e-12 * (c + std::abs(b) * t + a * t * t));
  }
}

TEST_CASE("touch_time is the first time the linear path comes within reach + margin") {
  const double reach = 0.58e-3, margin = 1e-5;
  // Head-on at 200 m/s from 3 mm: (3 mm - reach - margin) / 200.
  CHECK(touch_time(V3(3e-3, 0, 0), V3(-200, 0, 0), reach, margin) ==
        doctest::Approx((3e-3 - reach - margin) / 200).epsilon(1e-12).scale(0));
  // Drawing apart, even within the margin, or moving together: never.
  CHECK(touch_time(V3(reach + 1e-6, 0, 0), V3(5, 0, 0), reach, margin) == inf);
  CHECK(touch_time(V3(3e-3, 0, 0), V3(0, 0, 0), reach, margin) == inf);
  // Passing 1 mm apart: never; closing within the margin: now; touching: now.
  CHECK(touch_time(V3(3e-3, 1e-3, 0), V3(-200, 0, 0), reach, margin) == inf);
  CHECK(touch_time(V3(reach + 1e-6, 0, 0), V3(-5, 0, 0), reach, margin) == 0);
  CHECK(touch_time(V3(reach - 1e-6, 0, 0), V3(5, 0, 0), reach, margin) == 0);
  CHECK(touch_time(V3(std::nan(""), 0, 0), V3(5, 0, 0), reach, margin) == 0);

  // Random paths, mostly aimed at each other, against dense sampling: apart before, within
  // reach + margin at the time.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> position(-4e-3, 4e-3), closing(-50, 200),
      sideways(-40, 40);
  int met = 0, missed = 0;
  for (int k = 0; k < 2000; ++k) {
    const V3 dx(position(rng), position(rng), position(rng));
    const V3 dv = -closing(rng) * dx.normalized() + V3(sideways(rng), sideways(rng), sideways(rng));
    if (dx.norm() <= reach + margin) continue;
    const double t = touch_time(dx, dv, reach, margin);
    REQUIRE(t > 0);
    const double horizon = 1e-4;  // s: well beyond any first meeting here
    const double last = t == inf ? horizon : t;
    for (int s = 0; s < 200; ++s)
      CHECK((dx + (last * s / 200.0) * dv).norm() > reach + margin);
    if (t != inf) {
      ++met;
      CHECK((dx + t * dv).norm() == doctest::Approx(reach + margin).epsilon(1e-9).scale(0));
    } else {
      ++missed;
    }
  }
  CHECK(met > 300);
  CHECK(missed > 300);
}
