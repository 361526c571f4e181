// peendem/core/material.hpp: isotropic linear-elastic material of a shot or a target. SI units.
#pragma once

#include <limits>

#include "peendem/core/error.hpp"

namespace peendem {

/// Young's modulus E (Pa), Poisson's ratio nu (-), density rho (kg/m^3).
/// The constructor validates: E > 0 (infinity allowed: a rigid body), -1 < nu < 0.5, rho > 0.
template <class T = double>
class Material {
public:
  Material(T youngs_modulus, T poisson_ratio, T density)
      : youngs_modulus_(youngs_modulus), poisson_ratio_(poisson_ratio), density_(density) {
    if (!(youngs_modulus > T(0)))  // allows +inf (rigid), rejects NaN, 0, negatives
      detail::throw_out_of_range("youngs_modulus", detail::format_value(youngs_modulus),
                                 "(0, inf]");
    require_in("poisson_ratio", poisson_ratio, T(-1), bound::open, T(0.5), bound::open);
    require_positive("density", density);
  }

  /// The paper's steel: 200 GPa, 0.3, 7800 kg/m^3.
  static Material steel() { return Material(T(200e9), T(0.3), T(7800)); }

  [[nodiscard]] T youngs_modulus() const noexcept { return youngs_modulus_; }
  [[nodiscard]] T poisson_ratio() const noexcept { return poisson_ratio_; }
  [[nodiscard]] T density() const noexcept { return density_; }
  /// G = E / (2 (1 + nu)).
  [[nodiscard]] T shear_modulus() const noexcept {
    return youngs_modulus_ / (T(2) * (T(1) + poisson_ratio_));
  }
  [[nodiscard]] bool rigid() const noexcept {
    return youngs_modulus_ == std::numeric_limits<T>::infinity();
  }

private:
  T youngs_modulus_, poisson_ratio_, density_;
};

}  // namespace peendem
