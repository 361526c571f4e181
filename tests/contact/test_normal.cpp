// Normal laws: Hertz and linear force formulas, scalar and xsimd batch from one text, and the
// linear spring-dashpot impact against its closed forms.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <xsimd/xsimd.hpp>

#include "peendem/peendem.hpp"

using namespace peendem;

TEST_CASE_TEMPLATE("Hertz force: scalar and batch evaluate the same text", T, double, float) {
  using B = xsimd::batch<T>;
  alignas(64) T overlaps[B::size];
  for (std::size_t i = 0; i < B::size; ++i) overlaps[i] = T(1e-6) * T(i + 1);
  const B f = HertzNormal::elastic_force(B(T(3.5e7)), B::load_aligned(overlaps));
  const B g = HertzNormal::damping_scale(B(T(2.0)), B::load_aligned(overlaps));
  for (std::size_t i = 0; i < B::size; ++i) {
    const T d = overlaps[i];
    CHECK(f.get(i) == doctest::Approx(double(T(3.5e7) * d * std::sqrt(d))).epsilon(1e-6).scale(0));
    CHECK(HertzNormal::elastic_force(T(3.5e7), d) == f.get(i));
    CHECK(g.get(i) == doctest::Approx(2.0 * std::pow(double(d), 0.25)).epsilon(1e-5).scale(0));
  }
}

TEST_CASE("linear spring-dashpot impact: duration pi sqrt(m/k) and exact CoR with tension") {
  const auto steel = Material<double>::steel();
  const auto shot = Body<double>::solid_sphere(0.29e-3, 7800.0);
  const auto pair = sphere_wall(steel, shot.radius, shot.mass, steel);
  const double k = 2e6;
  const double t_c = std::numbers::pi * std::sqrt(shot.mass / k);
  const auto setup = impact_at_touch<double>(shot, std::nullopt, pair, 10.0, 90, 1.0, 1.0, 0.0);
  ContactLaw<LinearNormal, NoDamping> elastic{LinearNormal(k)};
  const auto r = simulate_impact(elastic, setup, FixedStep{t_c / 400, 0.5});
  CHECK(r.contact_duration == doctest::Approx(t_c).epsilon(1e-3).scale(0));
  CHECK(r.max_overlap == doctest::Approx(10.0 * std::sqrt(shot.mass / k)).epsilon(1e-4).scale(0));
  CHECK(r.cor_normal == doctest::Approx(1.0).epsilon(1e-6).scale(0));
  for (double e : {0.2, 0.5, 0.9}) {
    CAPTURE(e);
    const auto damped = impact_at_touch<double>(shot, std::nullopt, pair, 10.0, 90, e, e, 0.0);
    // Tsuji's beta is the closed form of the linear dashpot: exact in continuous time.
    ContactLaw<LinearNormal, TsujiDamping> tsuji{LinearNormal(k)};
    CHECK(simulate_impact(tsuji, damped, FixedStep{t_c / 4000, 0.5}).cor_normal ==
          doctest::Approx(e).epsilon(2e-3).scale(0));
    ContactLaw<LinearNormal, ExactRestitution> exact{LinearNormal(k)};
    exact.damping.no_tension = true;
    CHECK(simulate_impact(exact, damped, ResolvedContact{64}).cor_normal == doctest::Approx(e).epsilon(1e-4).scale(0));
  }
  CHECK_THROWS_WITH_AS(LinearNormal(-1.0), doctest::Contains("stiffness"), peendem::invalid_argument);
}

TEST_CASE("an empty policy costs no storage") {
  static_assert(std::is_empty_v<HertzNormal>);
  static_assert(std::is_empty_v<NoTangential>);
  static_assert(std::is_empty_v<NoTangential::History<double>>);
  static_assert(sizeof(MindlinTangential::History<double>) == 3 * sizeof(double));
  // Only the damping rule's no_tension flag is stored.
  static_assert(sizeof(HertzExact) == sizeof(bool));
  static_assert(sizeof(HertzMindlinExact) == sizeof(bool));
  CHECK(HertzExact::needs_history == false);
  CHECK(HertzMindlinExact::needs_history == true);
}
