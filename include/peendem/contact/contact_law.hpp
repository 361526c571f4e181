// peendem/contact/contact_law.hpp: a contact law composed at compile time from a normal law,
// a damping rule and a tangential law, e.g. ContactLaw<HertzNormal, ExactRestitution,
// MindlinTangential>. SI units.
//
// evaluate() is written once over the number type S; the scalar pair loop and the xsimd batch
// loop instantiate the same text.
#pragma once

#include <algorithm>
#include <cmath>
#include <type_traits>

#include "peendem/contact/damping.hpp"
#include "peendem/contact/normal.hpp"
#include "peendem/contact/tangential.hpp"
#include "peendem/core/effective.hpp"
#include "peendem/core/lanes.hpp"

PEENDEM_INTRINSIC_WARNINGS_OFF

namespace peendem {

/// Per-pair constants of a contact, fixed when the contact starts (the CoR is fixed then).
template <class S>
struct ContactCoefficients {
  S stiffness;               ///< normal law stiffness k (Hertz: 4/3 E* sqrt(R*))
  S sqrt_mass_stiffness;     ///< sqrt(m* k)
  S normal_damping;          ///< alpha (dimensionless), from the normal CoR
  S shear_stiffness_factor;  ///< 8 G* sqrt(R*)
  S effective_mass;          ///< m*
  S tangential_damping;      ///< 2 sqrt(5/6) |beta_t|, from the tangential CoR
  S friction;                ///< mu
};

/// The kinematics of one contact.
template <class S>
struct ContactKinematics {
  S overlap;                 ///< delta > 0 in contact (m)
  Vec3<S> normal;            ///< unit, from body j to body i
  Vec3<S> relative_velocity;  ///< velocity of i's contact point minus j's (m/s)
};

/// What a contact does to body i (body j receives the opposite force).
template <class S>
struct ContactForce {
  S normal_force;      ///< F_n along +normal (N); >= 0 with no_tension
  Vec3<S> tangential;  ///< tangential force on i (N), acts at the contact point
  Vec3<S> total;       ///< F_n n + tangential
};

template <class Normal, class Damping = NoDamping, class Tangential = NoTangential>
struct ContactLaw {
  using normal_law = Normal;
  using damping_rule = Damping;
  using tangential_law = Tangential;
  static constexpr bool needs_history = Tangential::needs_history;
  template <class S>
  using History = typename Tangential::template History<S>;

  [[no_unique_address]] Normal normal{};
  [[no_unique_address]] Damping damping{};
  [[no_unique_address]] Tangential tangential{};

  /// Coefficients of a pair with given properties and CoRs. `steps_per_contact` names the
  /// scheme that integrates the contact (restitution_map.hpp; 0 = continuous time).
  template <class T>
  ContactCoefficients<T> coefficients(const PairProperties<T>& p, double normal_restitution,
                                      double tangential_restitution, double friction,
                                      int steps_per_contact = 0) const {
    require_restitution("tangential_restitution", tangential_restitution);
    require_non_negative("friction", friction);
    const T k = normal.stiffness(p);
    ContactCoefficients<T> c;
    c.stiffness = k;
    c.sqrt_mass_stiffness = std::sqrt(p.effective_mass * k);
    c.normal_damping = T(damping.template alpha<Normal>(normal_restitution, steps_per_contact));
    c.shear_stiffness_factor = T(8) * p.effective_shear_modulus * std::sqrt(p.effective_radius);
    c.effective_mass = p.effective_mass;
    c.tangential_damping =
        Damping::damped ? T(2 * std::sqrt(5.0 / 6.0) * std::abs(tsuji_beta(tangential_restitution)))
                        : T(0);
    c.friction = T(friction);
    return c;
  }

  /// Force on body i. Lanes with overlap <= 0 must be masked by the caller; the formula stays
  /// finite there (overlap is clamped at zero inside).
  template <class S>
  ContactForce<S> evaluate(const ContactCoefficients<S>& c, const ContactKinematics<S>& kin,
                           History<S>& history, S dt) const {
    using std::max;
    const S overlap = max(kin.overlap, S(0));
    const S approach = -dot(kin.relative_velocity, kin.normal);  // > 0 while closing
    S fn = Normal::elastic_force(c.stiffness, overlap);
    if constexpr (Damping::damped)
      fn = fn + c.normal_damping * Normal::damping_scale(c.sqrt_mass_stiffness, overlap) * approach;
    if (damping.no_tension) fn = max(fn, S(0));

    ContactForce<S> out{fn, {S(0), S(0), S(0)}, fn * kin.normal};
    if constexpr (Tangential::needs_history) {
      const Vec3<S> vt = kin.relative_velocity + approach * kin.normal;
      TangentialInput<S> tin{kin.normal,          vt,
                             overlap,             max(fn, S(0)),
                             c.shear_stiffness_factor, c.effective_mass,
                             c.tangential_damping, c.friction,
                             dt};
      out.tangential = tangential.force(tin, history);
      out.total = out.total + out.tangential;
    }
    return out;
  }
};

/// Common sets, named.
using HertzElastic = ContactLaw<HertzNormal, NoDamping, NoTangential>;
using HertzTsuji = ContactLaw<HertzNormal, TsujiDamping, NoTangential>;
using HertzExact = ContactLaw<HertzNormal, ExactRestitution, NoTangential>;
using HertzMindlinTsuji = ContactLaw<HertzNormal, TsujiDamping, MindlinTangential>;
using HertzMindlinExact = ContactLaw<HertzNormal, ExactRestitution, MindlinTangential>;

}  // namespace peendem

PEENDEM_INTRINSIC_WARNINGS_ON
