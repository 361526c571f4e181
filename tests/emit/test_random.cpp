// The emitters' variates: fixed engine sequence, exact uniform mapping, moments of the
// exponential and normal variates.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>

#include "peendem/emit/detail/random.hpp"

using peendem::detail::emit_engine;

TEST_CASE("engine sequence is the one the standard fixes") {
  // [rand.predef]: the 10000th output of a default-constructed mt19937_64.
  emit_engine engine;
  engine.discard(9999);
  CHECK(engine() == 9981545732273789042ULL);
}

TEST_CASE("uniforms map the top 53 bits exactly") {
  emit_engine a(5), b(5);
  for (int i = 0; i < 1000; ++i) {
    const std::uint64_t bits = b() >> 11;
    const double u = peendem::detail::uniform_01(a);
    REQUIRE(u == std::ldexp(double(bits), -53));
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
  }
  emit_engine c(9), d(9);
  for (int i = 0; i < 1000; ++i) {
    const double u = peendem::detail::uniform_open_01(c);
    REQUIRE(u == std::ldexp(double(d() >> 11) + 0.5, -53));
    REQUIRE(u > 0.0);
    REQUIRE(u < 1.0);
  }
}

TEST_CASE("exponential, normal and disc variates have the right moments") {
  emit_engine engine(123);
  const int n = 200000;
  double e1 = 0, e2 = 0, z1 = 0, z2 = 0, z4 = 0, r2 = 0;
  for (int i = 0; i < n; ++i) {
    const double e = peendem::detail::exponential_1(engine);
    e1 += e;
    e2 += e * e;
    const double z = peendem::detail::standard_normal(engine);
    z1 += z;
    z2 += z * z;
    z4 += z * z * z * z;
    const auto p = peendem::detail::uniform_in_unit_disc(engine);
    REQUIRE(p.radius_squared < 1.0);
    r2 += p.radius_squared;
  }
  // Exponential(1): mean 1, E[x^2] = 2. Normal: mean 0, variance 1, E[z^4] = 3.
  // Uniform disc: E[r^2] = 1/2. Tolerances ~5 standard errors.
  const double se = 1 / std::sqrt(double(n));
  CHECK(e1 / n == doctest::Approx(1.0).epsilon(5 * se).scale(0));
  CHECK(e2 / n == doctest::Approx(2.0).epsilon(5 * std::sqrt(20.0) / 2 * se).scale(0));
  CHECK(std::abs(z1 / n) < 5 * se);
  CHECK(z2 / n == doctest::Approx(1.0).epsilon(5 * std::sqrt(2.0) * se).scale(0));
  CHECK(z4 / n == doctest::Approx(3.0).epsilon(5 * std::sqrt(96.0) / 3 * se).scale(0));
  CHECK(r2 / n == doctest::Approx(0.5).epsilon(5 * 0.58 * se).scale(0));
}
