// peendem/restitution/impact_info.hpp: what a shot-target restitution model may look at, and
// the interface every model offers. SI units (m/s); angles in degrees.
//
// A restitution model is a small value type with
//   T normal(const ImpactInfo<T>&) const       normal CoR, e_n = -v_n,out / v_n,in
//   T tangential(const ImpactInfo<T>&) const   tangential CoR, e_t = v_t,out / v_t,in
//   static constexpr bool needs_spot_count         reads ImpactInfo::spot_count
//   static constexpr bool needs_impact_conditions  reads impact_speed and impact_angle
// so a caller fills (and pays for) only what the model reads: without needs_spot_count no
// SpotCounter is needed. Each returned CoR is in (0, 1]. A model chosen at run time among
// others may also offer
//   bool reads_spot_count() const                  whether this one reads the count now
// (Simulation then counts only where it does, or where SceneSettings::record_spot_counts).
#pragma once

#include <concepts>
#include <cstdint>
#include <type_traits>

namespace peendem {

template <class T = double>
struct ImpactInfo {
  T impact_speed = T(0);     ///< |v| at first contact (m/s)
  T impact_angle = T(90);    ///< between the velocity and the target surface (deg), 90 = normal
  std::uint32_t spot_count = 0;  ///< earlier impacts at this spot; 0 for the first hit
  /// The paper's "impact no." at the spot: 1 for the first hit.
  [[nodiscard]] constexpr std::uint32_t impact_number() const noexcept { return spot_count + 1; }
};

template <class P, class T>
concept RestitutionModel = requires(const P& model, const ImpactInfo<T>& impact) {
  { model.normal(impact) } -> std::convertible_to<T>;
  { model.tangential(impact) } -> std::convertible_to<T>;
  requires std::same_as<std::remove_cv_t<decltype(P::needs_spot_count)>, bool>;
  requires std::same_as<std::remove_cv_t<decltype(P::needs_impact_conditions)>, bool>;
  std::bool_constant<P::needs_spot_count>{};
  std::bool_constant<P::needs_impact_conditions>{};
};

}  // namespace peendem
