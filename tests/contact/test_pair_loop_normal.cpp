// Tests of contact/pair_loop.hpp for the normal-only laws in double (Hertz elastic and
// Tsuji-damped): batch against scalar against the per-pair reference, accumulation, tails, edge
// cases (tests/support/pair_loop_cases.hpp), plus a closed form and the empty-policy check.
#include "support/pair_loop_cases.hpp"

using namespace peendem;
using pair_loop_test::Case;

PAIR_LOOP_LAW_TESTS(Case<double, HertzElastic>, Case<double, HertzTsuji>)

TEST_CASE("closed form: Tsuji-damped Hertz force of one approaching pair") {
  // F_n = k delta^1.5 + alpha sqrt(m* k) delta^0.25 v_approach, along +x on i.
  ParticleStore<double> st;
  ParticleInit<double> a, b;
  a.radius = b.radius = 1e-3, a.mass = b.mass = 3e-5;
  a.position = {0, 0, 0}, b.position = {1.99e-3, 0, 0};
  a.velocity = {2, 0, 0};
  st.add(a), st.add(b);
  std::vector<std::uint32_t> i{1}, j{0};  // i = particle 1, normal from 0 to 1 = +x
  const auto props = sphere_sphere(Material<double>::steel(), 1e-3, 3e-5,
                                   Material<double>::steel(), 1e-3, 3e-5);
  const HertzTsuji law{};
  const auto c = law.coefficients(props, 0.5, 1.0, 0.0);
  st.clear_forces();
  add_pair_forces(law, c, st, PairList{i.data(), j.data(), 1});
  const double delta = 2e-3 - 1.99e-3, approach = 2.0;
  const double k = 4.0 / 3 * props.effective_youngs_modulus * std::sqrt(props.effective_radius);
  const double alpha = std::sqrt(5.0) * std::abs(tsuji_beta(0.5));
  const double fn = k * std::pow(delta, 1.5) +
                    alpha * std::sqrt(props.effective_mass * k) * std::pow(delta, 0.25) * approach;
  CHECK(st.force[1].x() == doctest::Approx(fn).epsilon(1e-12).scale(0));
  CHECK(st.force[0].x() == doctest::Approx(-fn).epsilon(1e-12).scale(0));
  CHECK(st.force[1].y() == 0.0);
}

TEST_CASE("an empty tangential policy costs no history storage") {
  static_assert(pair_history_t<HertzTsuji, double>::slot_count == 0);
  static_assert(pair_history_t<HertzMindlinTsuji, double>::slot_count == 3);
  static_assert(std::is_empty_v<HertzTsuji::History<xsimd::batch<double>>>);
  CHECK(true);
}
