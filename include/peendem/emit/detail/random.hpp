// peendem/emit/detail/random.hpp: platform-independent random variates for the emitters.
//
// The standard fixes std::mt19937_64's output sequence exactly, but not what
// std::uniform_real_distribution or std::normal_distribution make of it, so the variates are
// derived here by hand. Uniforms and the rejection-sampled disc are exact IEEE arithmetic and
// bit-identical everywhere; exponential and normal variates also call std::log (and sqrt,
// which IEEE rounds exactly): std::log is not required to be correctly rounded, so on an
// unusual libm a variate may differ in its last bit.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace peendem::detail {

using emit_engine = std::mt19937_64;

/// Uniform on [0, 1): the top 53 bits of one draw, scaled by 2^-53.
inline double uniform_01(emit_engine& engine) {
  return static_cast<double>(engine() >> 11) * 0x1.0p-53;
}

/// Uniform on (0, 1): the 53-bit grid shifted by half a step, so log() never sees 0.
inline double uniform_open_01(emit_engine& engine) {
  return (static_cast<double>(engine() >> 11) + 0.5) * 0x1.0p-53;
}

/// Exponential with rate 1 (mean 1), by inversion.
inline double exponential_1(emit_engine& engine) { return -std::log(uniform_open_01(engine)); }

/// A point uniform in the unit disc, by rejection from the square (no trigonometry).
struct DiscPoint {
  double x, y, radius_squared;
};
inline DiscPoint uniform_in_unit_disc(emit_engine& engine) {
  for (;;) {
    const double x = 2.0 * uniform_01(engine) - 1.0;
    const double y = 2.0 * uniform_01(engine) - 1.0;
    const double r2 = x * x + y * y;
    if (r2 < 1.0) return {x, y, r2};
  }
}

/// A standard normal variate by Marsaglia's polar method (Marsaglia & Bray 1964); the second
/// variate of each pair is discarded so that the stream position depends on nothing else.
inline double standard_normal(emit_engine& engine) {
  for (;;) {
    const DiscPoint p = uniform_in_unit_disc(engine);
    if (p.radius_squared == 0.0) continue;
    return p.x * std::sqrt(-2.0 * std::log(p.radius_squared) / p.radius_squared);
  }
}

}  // namespace peendem::detail
