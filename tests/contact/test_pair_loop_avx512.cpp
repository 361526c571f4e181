// The AVX-512 passes of the pair loop (contact/detail/avx512_passes.hpp): the vector contact
// test and compaction, the packed x, y, z, r copy, the per-particle row accumulator and its
// thread buffer, against the scalar loop, which has none of them. On builds without AVX-512
// the same checks run against the portable batch loop.
#include <doctest/doctest.h>

#include <cmath>

#include "../support/pair_loop_cases.hpp"

using namespace peendem;
using pair_loop_test::eps;
using pair_loop_test::random_scene;
using pair_loop_test::steel_coefficients;

namespace {

/// |a - b|_inf over all particles' forces and torques, and the largest |a|.
template <class T>
std::pair<T, T> difference(const ParticleStore<T>& a, const ParticleStore<T>& b) {
  T diff = 0, scale = 0;
  for (std::size_t p = 0; p < a.size(); ++p)
    for (int c = 0; c < 3; ++c) {
      diff = std::max({diff, std::abs(a.force[p][c] - b.force[p][c]),
                       std::abs(a.torque[p][c] - b.torque[p][c])});
      scale = std::max({scale, std::abs(a.force[p][c]), std::abs(a.torque[p][c])});
    }
  return {diff, scale};
}

}  // namespace

TEST_CASE("the AVX-512 loop is the one this build runs for unit-stride double particles") {
  constexpr bool vector = detail::vector_listing<simd_lanes<>, double, StoreAccess<double>>;
#if PEENDEM_AVX512_LISTING
  CHECK(vector);
  CHECK(HasSoaOutputs<StoreAccess<double>>);
#else
  CHECK(!vector);
#endif
  CHECK(!detail::vector_listing<scalar_lanes, double, StoreAccess<double>>);
  CHECK(!detail::vector_listing<simd_lanes<>, double, StridedParticles<double>>);
}

TEST_CASE_TEMPLATE("batch and scalar loops agree over many chunks, particle counts off the "
                   "lane width, repeated calls and a growing buffer", T, double, float) {
  using Law = HertzMindlinTsuji;
  const Law law{};
  const auto c = steel_coefficients<Law, T>();
  const T dt = T(1e-8);
  // 229 and then 331 particles: neither a multiple of 8 or 16, so the flush's tail runs; the
  // second scene is larger, so the thread's buffers grow between calls.
  for (const int n : {229, 331, 229}) {
    auto batch = random_scene<T>(n, unsigned(n), 4.4e-3);
    auto scalar = batch;
    REQUIRE(batch.first.size() > 3 * detail::pair_chunk);  // several chunks, and a partial one
    pair_history_t<Law, T> hb(batch.first.size()), hs(batch.first.size());
    for (std::size_t k = 0; k < hb.size(); ++k)  // some history in every pair, in contact or not
      for (int q = 0; q < 3; ++q) hb.slot(q)[k] = hs.slot(q)[k] = T(1e-9) * T(q + 1);
    std::size_t touching = 0;
    for (int call = 0; call < 3; ++call) {  // forces add up call after call
      add_pair_forces(law, c, batch.store, batch.pairs(), hb, dt);
      add_pair_forces<scalar_lanes>(law, c, scalar.store, scalar.pairs(), hs, dt);
      const auto [diff, scale] = difference(batch.store, scalar.store);
      REQUIRE(scale > 0);
      // The sums of one particle differ by their order only (rows summed, then added).
      CHECK(diff <= T(256) * eps<T>() * scale);
      // Springs pair by pair, to the suite's bound for Mindlin (64 ulps scaled by the overlap's
      // condition number, tests/support/pair_loop_cases.hpp), per call.
      const std::vector<double> cond = pair_loop_test::overlap_condition(scalar);
      touching = 0;
      for (std::size_t k = 0; k < hb.size(); ++k) {
        const bool in_contact = hs.slot(0)[k] != T(0) || hs.slot(1)[k] != T(0);
        touching += in_contact;
        T diff_k = 0, size_k = 0;
        for (int q = 0; q < 3; ++q) {
          diff_k = std::max(diff_k, std::abs(hb.slot(q)[k] - hs.slot(q)[k]));
          size_k = std::max(size_k, std::abs(hs.slot(q)[k]));
          if (!in_contact) CHECK(hb.slot(q)[k] == T(0));  // reset where the scalar loop reset it
        }
        CHECK(double(diff_k) <= (call + 1) * 64.0 * cond[k] * double(eps<T>()) * double(size_k));
      }
    }
    CHECK(touching > 100);
    CHECK(touching < hb.size());
  }
}

TEST_CASE("an {i, j} record list (stride 2) gives the unit-stride list's forces") {
  using Law = HertzTsuji;
  const Law law{};
  const auto c = steel_coefficients<Law, double>();
  auto a = random_scene<double>(150, 7u, 3.8e-3);
  auto b = a;
  std::vector<std::uint32_t> records;
  for (std::size_t k = 0; k < a.first.size(); ++k)
    records.push_back(a.first[k]), records.push_back(a.second[k]);
  add_pair_forces(law, c, a.store, a.pairs(), 0.0);
  add_pair_forces(law, c, b.store, PairList{records.data(), records.data() + 1, a.first.size(), 2},
                  0.0);
  const auto [diff, scale] = difference(a.store, b.store);
  REQUIRE(scale > 0);
  CHECK(diff <= 256 * eps<double>() * scale);
}

TEST_CASE("beyond packed_rows_limit particles: the vector listing with scalar motion loads and "
          "direct sums gives the scalar loop's forces") {
  using Law = HertzMindlinTsuji;
  const Law law{};
  const auto c = steel_coefficients<Law, double>();
  auto batch = random_scene<double>(240, 11u, 4.0e-3);
  // Far particles up to one past the limit; the last one touches particle 0, so the pair list
  // reaches beyond the limit and the AVX-512 loop leaves the per-particle rows out.
  const std::size_t last = detail::packed_rows_limit;
  for (std::size_t p = batch.store.size(); p <= last; ++p) {
    ParticleInit<double> init;
    init.radius = 0.5e-3, init.mass = 4e-6;
    init.position = {1.0 + 1e-2 * double(p % 1000), 1.0 + 1e-2 * double(p / 1000), 1.0};
    batch.store.add(init);
  }
  {
    ParticleInit<double> touching;
    touching.radius = 0.5e-3, touching.mass = 4e-6;
    touching.position = batch.store.position[0] + Eigen::Vector3d(0.9e-3, 0, 0);
    touching.velocity = {-0.3, 0.1, 0.0};
    touching.angular_velocity = {10.0, -20.0, 5.0};
    batch.store.remove_at(last);
    batch.store.add(touching);
  }
  REQUIRE(batch.store.size() == last + 1);
  batch.first.push_back(0), batch.second.push_back(std::uint32_t(last));
  auto scalar = batch;
  pair_history_t<Law, double> hb(batch.first.size()), hs(batch.first.size());
  REQUIRE(detail::index_bound(batch.pairs()) > detail::packed_rows_limit);
  for (int call = 0; call < 2; ++call) {
    add_pair_forces(law, c, batch.store, batch.pairs(), hb, 1e-8);
    add_pair_forces<scalar_lanes>(law, c, scalar.store, scalar.pairs(), hs, 1e-8);
  }
  const auto [diff, scale] = difference(batch.store, scalar.store);
  REQUIRE(scale > 0);
  CHECK(diff <= 256 * eps<double>() * scale);
  CHECK(batch.store.force[last].norm() > 0);  // the far pair is in contact
}
