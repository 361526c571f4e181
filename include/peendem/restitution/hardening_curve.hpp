// peendem/restitution/hardening_curve.hpp: CoR as a function e(n) of the impact number n at
// the spot (n = 1 for the first hit). Dimensionless.
//
// The default curve saturates as the surface work-hardens:
//   e(n) = e_inf - (e_inf - e_1) exp(-(n - 1) / n0).
// Its constants are a least-squares fit to the paper's Table 1 (0.396, 0.540, 0.583, 0.763 at
// n = 1..4), subject to e_inf <= 1: unconstrained, the minimum runs off to n0 -> inf and
// e_inf -> inf (a straight line), because the table still rises steeply at n = 4. With the
// bound active the fit is e_inf = 1, e_1 = 0.390201, n0 = 3.836473; residual sum of squares
// 4.912e-3 (RMS 0.035): 0.390, 0.530, 0.638, 0.721 against the table. Beyond the table it
// is an extrapolation toward e = 1 (e(8) = 0.90, e(12) = 0.97), unlike ImpactCountTable,
// which holds 0.763; which is nearer the physics the paper does not say.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>

#include "peendem/core/error.hpp"
#include "peendem/restitution/impact_info.hpp"

namespace peendem {

/// e(n) = e_inf - (e_inf - e_1) exp(-(n - 1) / n0).
template <class T = double>
class SaturatingHardening {
public:
  /// e_1, e_inf in (0, 1], n0 > 0; throws peendem::invalid_argument naming the parameter.
  SaturatingHardening(T first_impact_restitution, T saturated_restitution, T decay_impacts)
      : first_(first_impact_restitution), saturated_(saturated_restitution), decay_(decay_impacts) {
    require_restitution("first_impact_restitution", first_);
    require_restitution("saturated_restitution", saturated_);
    require_positive("decay_impacts", decay_);
  }

  /// The fit to the paper's Table 1 described at the top of this header.
  static SaturatingHardening paper_fit() {
    return SaturatingHardening(T(0.3902013373502444), T(1), T(3.8364732003700377));
  }

  T operator()(std::uint32_t impact_number) const {
    return saturated_ - (saturated_ - first_) * std::exp(-(T(impact_number) - T(1)) / decay_);
  }
  [[nodiscard]] T first_impact_restitution() const noexcept { return first_; }
  [[nodiscard]] T saturated_restitution() const noexcept { return saturated_; }
  [[nodiscard]] T decay_impacts() const noexcept { return decay_; }

private:
  T first_, saturated_, decay_;
};

/// Restitution from user curves e(n), n = impact number 1, 2, ... . Each value is checked
/// when it is used: outside (0, 1] (or NaN) throws peendem::simulation_error.
template <class T = double, class Curve = SaturatingHardening<T>>
class HardeningCurve {
public:
  static constexpr bool needs_spot_count = true;
  static constexpr bool needs_impact_conditions = false;

  /// The paper fit, normal and tangential alike.
  HardeningCurve()
    requires std::is_same_v<Curve, SaturatingHardening<T>>
      : HardeningCurve(SaturatingHardening<T>::paper_fit()) {}
  /// One curve for normal and tangential.
  explicit HardeningCurve(Curve both) : normal_(both), tangential_(std::move(both)) {}
  HardeningCurve(Curve normal, Curve tangential)
      : normal_(std::move(normal)), tangential_(std::move(tangential)) {}

  [[nodiscard]] T normal(const ImpactInfo<T>& impact) const {
    return checked("normal", normal_, impact.impact_number());
  }
  [[nodiscard]] T tangential(const ImpactInfo<T>& impact) const {
    return checked("tangential", tangential_, impact.impact_number());
  }

private:
  static T checked(const char* which, const Curve& curve, std::uint32_t n) {
    const T e = static_cast<T>(curve(n));
    if (!(e > T(0) && e <= T(1)))
      throw simulation_error(std::string("HardeningCurve: the ") + which +
                             " curve gives e(" + std::to_string(n) + ") = " +
                             detail::format_value(e) + ", outside the allowed range (0, 1]");
    return e;
  }

  Curve normal_, tangential_;
};

/// HardeningCurve(f) with T taken from f's result: HardeningCurve([](std::uint32_t n) {...}).
template <class F>
HardeningCurve(F) -> HardeningCurve<std::decay_t<std::invoke_result_t<F&, std::uint32_t>>, F>;
template <class F>
HardeningCurve(F, F) -> HardeningCurve<std::decay_t<std::invoke_result_t<F&, std::uint32_t>>, F>;

}  // namespace peendem
