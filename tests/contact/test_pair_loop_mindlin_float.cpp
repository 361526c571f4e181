// Tests of contact/pair_loop.hpp for Hertz-Mindlin with per-pair history in float (16 lanes on
// AVX-512), as test_pair_loop_mindlin.cpp does for double.
#include "support/pair_loop_cases.hpp"

using namespace peendem;
using pair_loop_test::Case;

PAIR_LOOP_LAW_TESTS(Case<float, HertzMindlinTsuji>)
