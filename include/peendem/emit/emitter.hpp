// peendem/emit/emitter.hpp: what every particle source offers the time loop. SI units (s).
//
// An emitter hands out new particles in time order. `emit_until(time, sink)` calls
// `sink(const ParticleInit<T>&, T emission_time)` once for each particle whose emission time is
// <= time and that has not been handed out before, with position and velocity already advanced
// ballistically from the emission time to `time`, so a particle added at a step boundary is
// where free flight would have put it. How the calls split the time axis does not change what
// is emitted.
#pragma once

#include <concepts>
#include <cstddef>

#include "peendem/core/particles.hpp"

namespace peendem {

namespace detail {
/// The weakest sink an emitter must accept; used only to state the concept.
template <class T>
struct emission_sink_archetype {
  void operator()(const ParticleInit<T>&, T) const {}
};
}  // namespace detail

template <class E>
concept Emitter = requires(E& emitter, const E& const_emitter, typename E::scalar_type time) {
  typename E::scalar_type;
  emitter.emit_until(time, detail::emission_sink_archetype<typename E::scalar_type>{});
  { const_emitter.shots_emitted() } -> std::convertible_to<std::size_t>;
};

}  // namespace peendem
