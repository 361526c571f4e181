// Tests of contact/pair_loop.hpp for Hertz-Mindlin with per-pair history, double: batch against
// scalar against the per-pair reference over 4 steps of history, accumulation with torques,
// tails, edge cases (tests/support/pair_loop_cases.hpp).
#include "support/pair_loop_cases.hpp"

using namespace peendem;
using pair_loop_test::Case;

PAIR_LOOP_LAW_TESTS(Case<double, HertzMindlinTsuji>)

TEST_CASE("history size must match the pair count") {
  ParticleStore<double> st;
  std::vector<std::uint32_t> i{0}, j{1};
  pair_history_t<HertzMindlinTsuji, double> h(3);
  const auto c = pair_loop_test::steel_coefficients<HertzMindlinTsuji, double>();
  CHECK_THROWS_AS(add_pair_forces(HertzMindlinTsuji{}, c, st, PairList{i.data(), j.data(), 1}, h,
                                  1e-7),
                  peendem::invalid_argument);
}
