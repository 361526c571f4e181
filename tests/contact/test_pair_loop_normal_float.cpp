// Tests of contact/pair_loop.hpp for a normal-only law in float (16 lanes on AVX-512, so other
// tails and masks than double): Tsuji-damped Hertz, as test_pair_loop_normal.cpp does in double.
// The float elastic law adds no path the float Tsuji law lacks (same lanes and masks, velocity
// lanes only added), so it is not instantiated.
#include "support/pair_loop_cases.hpp"

using namespace peendem;
using pair_loop_test::Case;

PAIR_LOOP_LAW_TESTS(Case<float, HertzTsuji>)
