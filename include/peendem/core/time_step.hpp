// peendem/core/time_step.hpp: time-step scales of Hertz impacts. SI units.
#pragma once

#include <cmath>
#include <numbers>

#include "peendem/core/effective.hpp"
#include "peendem/core/error.hpp"

namespace peendem {

/// Rayleigh time step T_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766): the time a Rayleigh wave
/// takes to cross the sphere (Li, Xu & Thornton 2005, the form EDEM reports).
template <class T>
T rayleigh_time_step(T radius, const Material<T>& material) {
  require_positive("radius", radius);
  const T nu = material.poisson_ratio();
  return std::numbers::pi_v<T> * radius * std::sqrt(material.density() / material.shear_modulus()) /
         (T(0.1631) * nu + T(0.8766));
}

/// Hertz stiffness k = 4/3 E* sqrt(R*), so that F = k delta^(3/2).
template <class T>
T hertz_stiffness(const PairProperties<T>& p) {
  return T(4) / T(3) * p.effective_youngs_modulus * std::sqrt(p.effective_radius);
}

/// Closed-form elastic Hertz impact at relative normal speed v (Johnson 1985, sec. 11.4).
template <class T>
struct HertzImpact {
  T max_overlap;       ///< d_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5) (m)
  T peak_force;        ///< F_max = k d_max^(3/2) (N)
  T contact_duration;  ///< t_c = 2.868266 (m*^2 / (R* E*^2 v))^(1/5) (s)
};

template <class T>
HertzImpact<T> hertz_impact(const PairProperties<T>& p, T normal_speed) {
  require_positive("normal_speed", normal_speed);
  const T es = p.effective_youngs_modulus, rs = p.effective_radius, ms = p.effective_mass;
  const T d_max = std::pow(T(15) * ms * normal_speed * normal_speed / (T(16) * es * std::sqrt(rs)),
                           T(0.4));
  const T f_max = hertz_stiffness(p) * d_max * std::sqrt(d_max);
  // t_c = 2 I d_max / v with I = int_0^1 dx / sqrt(1 - x^(5/2)) = sqrt(pi) Gamma(7/5)/Gamma(9/10);
  // 2 I (15/16)^(2/5) = 2.868265699.
  const T t_c = T(2.868265699) * std::pow(ms * ms / (rs * es * es * normal_speed), T(0.2));
  return {d_max, f_max, t_c};
}

/// Hertz contact duration at a given relative normal speed (s).
template <class T>
T hertz_contact_duration(const PairProperties<T>& p, T normal_speed) {
  return hertz_impact(p, normal_speed).contact_duration;
}

/// How many steps of size dt resolve one contact of duration t_c.
template <class T>
T steps_per_contact(T contact_duration, T dt) {
  require_positive("contact_duration", contact_duration);
  require_positive("dt", dt);
  return contact_duration / dt;
}

}  // namespace peendem
