// Tests of contact/pair_loop.hpp for another normal law under the same loop: linear spring +
// Tsuji damping + Mindlin, double. Only what depends on the law: batch against scalar against the
// per-pair reference over 4 steps of history, and the edge cases (the loop's accumulation and
// tails are the Hertz-Mindlin tests'; its float path too).
#include "support/pair_loop_cases.hpp"

using namespace peendem;
using pair_loop_test::Case;
using Linear = Case<double, pair_loop_test::LinearMindlin>;

TEST_CASE_TEMPLATE("scalar loop matches the per-pair reference; batch matches scalar (scaled ulp bound)",
                   C, Linear) {
  pair_loop_test::batch_matches_scalar_and_reference<C>();
}
TEST_CASE_TEMPLATE("edge cases: gap, exact touch, huge overlap, rest, coincident centres", C, Linear) {
  pair_loop_test::edge_cases<C>();
}
