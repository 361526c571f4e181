// peendem/core/effective.hpp: effective pair properties of Hertz-Mindlin contact. SI units.
// Sources: Johnson, Contact Mechanics (1985), ch. 4 and 7; Mindlin (1949).
//   1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2     1/G* = (2-nu1)/G1 + (2-nu2)/G2
//   1/R* = 1/R1 + 1/R2                     1/m* = 1/m1 + 1/m2
// A wall is a flat (1/R2 = 0) of infinite mass (1/m2 = 0); a rigid wall (E2 = inf) drops its
// compliance terms.
#pragma once

#include <numbers>

#include "peendem/core/error.hpp"
#include "peendem/core/material.hpp"

namespace peendem {

template <class T = double>
struct PairProperties {
  T effective_youngs_modulus;  ///< E* (Pa)
  T effective_shear_modulus;   ///< G* (Pa)
  T effective_radius;          ///< R* (m)
  T effective_mass;            ///< m* (kg)
};

/// Mass of a solid sphere, m = 4/3 pi R^3 rho.
template <class T>
T sphere_mass(T radius, T density) {
  require_positive("radius", radius);
  require_positive("density", density);
  return T(4) / T(3) * std::numbers::pi_v<T> * radius * radius * radius * density;
}

/// Moment of inertia of a solid sphere, I = 2/5 m R^2.
template <class T>
T sphere_moment_of_inertia(T radius, T mass) {
  require_positive("radius", radius);
  require_positive("mass", mass);
  return T(2) / T(5) * mass * radius * radius;
}

namespace detail {
template <class T>
T normal_compliance(const Material<T>& m) {
  return m.rigid() ? T(0) : (T(1) - m.poisson_ratio() * m.poisson_ratio()) / m.youngs_modulus();
}
template <class T>
T shear_compliance(const Material<T>& m) {
  return m.rigid() ? T(0) : (T(2) - m.poisson_ratio()) / m.shear_modulus();
}
template <class T>
void require_deformable_pair(const Material<T>& a, const Material<T>& b) {
  if (a.rigid() && b.rigid())
    throw invalid_argument("youngs_modulus",
                           "youngs_modulus = inf on both bodies: two rigid bodies have no "
                           "Hertz stiffness; allowed range (0, inf) for at least one");
}
}  // namespace detail

/// Two spheres of radii r1, r2 and masses m1, m2.
template <class T>
PairProperties<T> sphere_sphere(const Material<T>& mat1, T r1, T m1, const Material<T>& mat2, T r2,
                                T m2) {
  require_positive("radius", r1);
  require_positive("radius", r2);
  require_positive("mass", m1);
  require_positive("mass", m2);
  detail::require_deformable_pair(mat1, mat2);
  return {T(1) / (detail::normal_compliance(mat1) + detail::normal_compliance(mat2)),
          T(1) / (detail::shear_compliance(mat1) + detail::shear_compliance(mat2)),
          r1 * r2 / (r1 + r2), m1 * m2 / (m1 + m2)};
}

/// A sphere on a flat wall of infinite mass (the wall's elasticity still enters E* and G*).
template <class T>
PairProperties<T> sphere_wall(const Material<T>& sphere, T radius, T mass, const Material<T>& wall) {
  require_positive("radius", radius);
  require_positive("mass", mass);
  detail::require_deformable_pair(sphere, wall);
  return {T(1) / (detail::normal_compliance(sphere) + detail::normal_compliance(wall)),
          T(1) / (detail::shear_compliance(sphere) + detail::shear_compliance(wall)), radius, mass};
}

}  // namespace peendem
