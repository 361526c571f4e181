// peendem/contact/damping.hpp: how a prescribed coefficient of restitution becomes the
// dimensionless damping alpha of F_n = F_e + alpha * damping_scale * v (normal.hpp).
#pragma once

#include <cmath>
#include <numbers>

#include "peendem/contact/restitution_map.hpp"
#include "peendem/core/error.hpp"
#include "peendem/core/lanes.hpp"

PEENDEM_INTRINSIC_WARNINGS_OFF

namespace peendem {

/// Tsuji's beta = ln e / sqrt(ln^2 e + pi^2), the EDEM/LIGGGHTS recipe.
inline double tsuji_beta(double restitution) {
  require_restitution("restitution", restitution);
  const double l = std::log(restitution);
  return l / std::sqrt(l * l + std::numbers::pi * std::numbers::pi);
}

/// No damping: elastic contact (e = 1 whatever is prescribed).
struct NoDamping {
  static constexpr const char* name = "none";
  static constexpr bool damped = false;
  bool no_tension = false;
  template <class Normal>
  double alpha(double, int = 0) const {
    return 0.0;
  }
};

/// EDEM/LIGGGHTS (Tsuji et al. 1992): F_d = -2 sqrt(5/6) beta sqrt(S_n m*) v_n. Delivers the
/// prescribed e only when the force may pull at the end of contact and the step is fine; with
/// `no_tension` the rebound is faster (0.4 -> ~0.47, validation.md) and coarse steps add a
/// further error of first order in dt.
struct TsujiDamping {
  static constexpr const char* name = "tsuji";
  static constexpr bool damped = true;
  bool no_tension = false;
  template <class Normal>
  double alpha(double restitution, int = 0) const {
    return Normal::tsuji_alpha_per_beta * std::abs(tsuji_beta(restitution));
  }
};

/// The damping that makes the simulation deliver the prescribed e: alpha from the inverted
/// map of restitution_map.hpp, for the tension rule in force and for the scheme that
/// integrates the contact (steps_per_contact of a resolved contact; 0 = continuous time).
struct ExactRestitution {
  static constexpr const char* name = "exact";
  static constexpr bool damped = true;
  bool no_tension = false;
  template <class Normal>
  double alpha(double restitution, int steps_per_contact = 0) const {
    require_restitution("restitution", restitution);
    return RestitutionMap::cached<Normal>(no_tension, steps_per_contact).alpha(restitution);
  }
};

}  // namespace peendem

PEENDEM_INTRINSIC_WARNINGS_ON
