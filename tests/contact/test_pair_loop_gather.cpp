// Tests of contact/pair_loop.hpp's hardware-gather lanes (gather_mode::hardware): the same
// results as the scalar loop (scaled ulp bound of tests/support/pair_loop_cases.hpp), for a law
// that gathers velocities (Tsuji, double: 64-bit indices) and one that gathers velocities and
// spins (Mindlin, float: 32-bit indices, 16 lanes).
#include "support/pair_loop_cases.hpp"

using namespace peendem;
using pair_loop_test::Case;

TEST_CASE_TEMPLATE("hardware gathers (gather_mode::hardware) give the scalar-load results", C,
                   Case<double, HertzTsuji>, Case<float, HertzMindlinTsuji>) {
  pair_loop_test::hardware_gathers_match<C>();
}
