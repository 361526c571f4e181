// peendem/contact/tangential.hpp: tangential contact laws. SI units.
#pragma once

#include <cmath>

#include "peendem/core/lanes.hpp"

PEENDEM_INTRINSIC_WARNINGS_OFF

namespace peendem {

/// Tangential inputs of one contact (all lanes of a batch at once when S is a batch).
template <class S>
struct TangentialInput {
  Vec3<S> normal;             ///< unit normal, pointing from body j to body i
  Vec3<S> tangential_velocity;  ///< relative velocity of i's contact point w.r.t. j's, in the tangent plane
  S overlap;                  ///< delta (m)
  S normal_force;             ///< F_n >= 0 (N), the Coulomb limit is mu F_n
  S shear_stiffness_factor;   ///< 8 G* sqrt(R*), so that S_t = factor * sqrt(delta) (N/m^1.5)
  S effective_mass;           ///< m* (kg)
  S damping_factor;           ///< 2 sqrt(5/6) |beta_t| (Tsuji, from the tangential CoR)
  S friction;                 ///< mu (Coulomb)
  S dt;                       ///< step (s) that advances the spring
};

/// Frictionless contact: no tangential force, no history.
struct NoTangential {
  static constexpr const char* name = "none";
  static constexpr bool needs_history = false;
  template <class S>
  struct History {};
  template <class S>
  Vec3<S> force(const TangentialInput<S>&, History<S>&) const {
    return {S(0), S(0), S(0)};
  }
};

/// Mindlin (1949) no-slip stiffness S_t = 8 G* sqrt(R* delta) with an incremental spring kept
/// per contact (the "tangential history" of LIGGGHTS), Tsuji damping -2 sqrt(5/6) beta_t
/// sqrt(S_t m*) v_t, and the Coulomb limit |F_t| <= mu F_n applied to the total (spring +
/// damping), after which the spring is set to carry the sliding force.
/// Approximate: no Mindlin-Deresiewicz micro-slip memory (loading/unloading paths).
struct MindlinTangential {
  static constexpr const char* name = "mindlin";
  static constexpr bool needs_history = true;
  template <class S>
  struct History {
    Vec3<S> spring{S(0), S(0), S(0)};  ///< accumulated tangential displacement (m)
  };

  template <class S>
  Vec3<S> force(const TangentialInput<S>& in, History<S>& h) const {
    using std::sqrt;
    const S zero(0);
    // Rotate the spring onto the current tangent plane, keeping its length.
    const S old_len2 = dot(h.spring, h.spring);
    Vec3<S> spring = h.spring - dot(h.spring, in.normal) * in.normal;
    const S new_len2 = dot(spring, spring);
    const S keep = sqrt(select(new_len2 > zero, old_len2 / select(new_len2 > zero, new_len2, S(1)), S(1)));
    spring = keep * spring + in.dt * in.tangential_velocity;

    const S stiffness = in.shear_stiffness_factor * sqrt(in.overlap);
    const S damping = in.damping_factor * sqrt(stiffness * in.effective_mass);
    Vec3<S> f = -(stiffness * spring) - damping * in.tangential_velocity;

    const S f2 = dot(f, f);
    const S limit = in.friction * in.normal_force;
    const auto sliding = f2 > limit * limit;
    const S scale = limit / sqrt(select(sliding, f2, S(1)));
    f = select(sliding, scale * f, f);
    // Sliding: the spring takes the whole Coulomb force. (The LIGGGHTS/LAMMPS reset,
    // spring = -(f + damping v_t)/S_t, leaves the spring pointing along the slip when the
    // damping force alone exceeds mu F_n, as it does at the touch of a fast oblique shot; the
    // spring then grows with S_t ~ sqrt(delta) and the friction force turns to push the slip.)
    const auto has_stiffness = stiffness > zero;
    const S inv_stiffness = S(1) / select(has_stiffness, stiffness, S(1));
    const Vec3<S> slid = -inv_stiffness * f;
    spring = select(sliding, slid, spring);
    h.spring = select(has_stiffness, spring, Vec3<S>{zero, zero, zero});
    return f;
  }
};

}  // namespace peendem

PEENDEM_INTRINSIC_WARNINGS_ON
