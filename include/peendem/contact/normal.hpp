// peendem/contact/normal.hpp: normal contact laws. SI units (m, N, kg, s).
//
// A normal law gives the elastic force F_e(delta) >= 0 and the factor that multiplies the
// dimensionless damping alpha, so that the normal force is
//     F_n = F_e(delta) + alpha * damping_scale(delta) * v_approach
// with v_approach > 0 while the bodies close. Each formula is a template over the number type S
// (float, double or an xsimd batch) and uses only arithmetic and sqrt found by ADL.
#pragma once

#include <cmath>
#include <numbers>

#include "peendem/core/effective.hpp"
#include "peendem/core/error.hpp"
#include "peendem/core/lanes.hpp"

PEENDEM_INTRINSIC_WARNINGS_OFF

namespace peendem {

/// Hertz (1882), Johnson (1985) eq. 4.22: F = 4/3 E* sqrt(R*) delta^(3/2).
/// Damping scale sqrt(m* k) delta^(1/4), the form of Tsuji et al. (1992) and EDEM/LIGGGHTS:
/// with it the achieved restitution depends on alpha alone (not on speed, size or material).
/// Approximate: small strain (delta / R* << 0.1), no plasticity, quasi-static elastic field.
struct HertzNormal {
  static constexpr const char* name = "hertz";
  /// alpha = tsuji_alpha_per_beta * |beta| turns Tsuji's beta into this law's alpha:
  /// 2 sqrt(5/6) |beta| sqrt(S_n m*), S_n = 2 E* sqrt(R* delta) = 3/2 k sqrt(delta).
  static constexpr double tsuji_alpha_per_beta = 2.2360679774997896964;  // sqrt(5)

  template <class T>
  static T stiffness(const PairProperties<T>& p) {
    return T(4) / T(3) * p.effective_youngs_modulus * std::sqrt(p.effective_radius);
  }
  template <class S>
  static S elastic_force(S stiffness, S overlap) {
    using std::sqrt;
    return stiffness * overlap * sqrt(overlap);
  }
  /// sqrt(m* k) delta^(1/4).
  template <class S>
  static S damping_scale(S sqrt_mass_stiffness, S overlap) {
    using std::sqrt;
    return sqrt_mass_stiffness * sqrt(sqrt(overlap));
  }
  /// Time scale of an impact at normal speed v: t0 = d0 / v with d0 = (m* v^2 / k)^(2/5);
  /// the elastic contact lasts 3.21807 t0.
  template <class T>
  static T impact_time_scale(T stiffness, T mass, T speed) {
    return std::pow(mass * speed * speed / stiffness, T(0.4)) / speed;
  }
  static constexpr double elastic_duration_in_time_scales = 3.2180654597;  // 2 I (5/4)^(2/5)
  /// delta = u^4 makes the dimensionless impact smooth in u (restitution_map.hpp):
  /// delta^(3/2) = u^6, delta^(1/4) = u.
  static constexpr int impact_smoothing_power = 4;
};

/// Linear spring-dashpot: F = k_n delta, damping scale sqrt(m* k_n) (Cundall & Strack 1979).
/// For comparison and for users who calibrate with it; k_n in N/m.
struct LinearNormal {
  static constexpr const char* name = "linear";
  static constexpr double tsuji_alpha_per_beta = 2.0;  // c = 2 |beta| sqrt(k m)

  double stiffness_N_per_m = 1e6;

  explicit LinearNormal(double stiffness = 1e6) : stiffness_N_per_m(stiffness) {
    require_positive("stiffness_N_per_m", stiffness);
  }
  template <class T>
  T stiffness(const PairProperties<T>&) const {
    return T(stiffness_N_per_m);
  }
  template <class S>
  static S elastic_force(S stiffness, S overlap) {
    return stiffness * overlap;
  }
  template <class S>
  static S damping_scale(S sqrt_mass_stiffness, S) {
    return sqrt_mass_stiffness;
  }
  template <class T>
  static T impact_time_scale(T stiffness, T mass, T) {
    return std::sqrt(mass / stiffness);
  }
  static constexpr double elastic_duration_in_time_scales = std::numbers::pi;
  /// The linear impact is smooth in delta itself (restitution_map.hpp).
  static constexpr int impact_smoothing_power = 1;
};

}  // namespace peendem

PEENDEM_INTRINSIC_WARNINGS_ON
