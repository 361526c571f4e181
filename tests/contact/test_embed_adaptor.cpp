// Tests of the embedding adaptors of contact/pair_loop.hpp: a host's array-of-structs grains
// (StridedParticles with a byte stride, pair records {i, j} with stride 2) and a host's own
// structure of arrays (separate_vec3) give the same forces and torques as peendem's ParticleStore,
// scalar and SIMD, float and double, with Mindlin history over several steps.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "peendem/contact/pair_loop.hpp"

using namespace peendem;

namespace {

template <class T>
struct Grain {  // a host's record: fields interleaved, host-only data in between
  T position[3];
  int tag;
  T velocity[3];
  T spin[3];
  T radius;
  T force[3];
  T torque[3];
};
struct Record {
  std::uint32_t i, j;
};

template <class T>
struct HostSoa {  // another host: its own separate arrays
  std::vector<T> x, y, z, vx, vy, vz, wx, wy, wz, r, fx, fy, fz, tx, ty, tz;
};

template <class T>
StridedParticles<T> view(std::vector<Grain<T>>& g) {
  const std::ptrdiff_t s = sizeof(Grain<T>);
  return {interleaved_vec3<const T>(g[0].position, s), interleaved_vec3<const T>(g[0].velocity, s),
          interleaved_vec3<const T>(g[0].spin, s),     {&g[0].radius, s},
          interleaved_vec3<T>(g[0].force, s),          interleaved_vec3<T>(g[0].torque, s)};
}
template <class T>
StridedParticles<T> view(HostSoa<T>& h) {
  return {separate_vec3<const T>(h.x.data(), h.y.data(), h.z.data()),
          separate_vec3<const T>(h.vx.data(), h.vy.data(), h.vz.data()),
          separate_vec3<const T>(h.wx.data(), h.wy.data(), h.wz.data()),
          {h.r.data(), sizeof(T)},
          separate_vec3<T>(h.fx.data(), h.fy.data(), h.fz.data()),
          separate_vec3<T>(h.tx.data(), h.ty.data(), h.tz.data())};
}

template <class T, class Lanes>
void check_host_layouts() {
  using Law = HertzMindlinTsuji;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  const int n = 150;
  std::vector<Grain<T>> aos(n);
  HostSoa<T> soa;
  ParticleStore<T> store;
  for (int p = 0; p < n; ++p) {
    ParticleInit<T> init;
    init.radius = T(0.5e-3 * (0.8 + 0.4 * u(rng)));
    init.mass = T(1e-5);
    for (int c = 0; c < 3; ++c) {
      init.position[c] = T(4.5e-3 * u(rng));
      init.velocity[c] = T(2 * u(rng) - 1);
      init.angular_velocity[c] = T(200 * u(rng) - 100);
    }
    store.add(init);
    Grain<T>& g = aos[p];
    g = {};
    g.tag = p;
    for (int c = 0; c < 3; ++c)
      g.position[c] = init.position[c], g.velocity[c] = init.velocity[c],
      g.spin[c] = init.angular_velocity[c];
    g.radius = init.radius;
    soa.x.push_back(init.position[0]), soa.y.push_back(init.position[1]);
    soa.z.push_back(init.position[2]);
    soa.vx.push_back(init.velocity[0]), soa.vy.push_back(init.velocity[1]);
    soa.vz.push_back(init.velocity[2]);
    soa.wx.push_back(init.angular_velocity[0]), soa.wy.push_back(init.angular_velocity[1]);
    soa.wz.push_back(init.angular_velocity[2]);
    soa.r.push_back(init.radius);
  }
  for (auto* v : {&soa.fx, &soa.fy, &soa.fz, &soa.tx, &soa.ty, &soa.tz}) v->assign(n, T(0));
  std::vector<Record> records;
  std::vector<std::uint32_t> first, second;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      if ((store.position[i] - store.position[j]).norm() <
          store.radius(i) + store.radius(j) + T(0.2e-3)) {
        records.push_back({std::uint32_t(i), std::uint32_t(j)});
        first.push_back(std::uint32_t(i)), second.push_back(std::uint32_t(j));
      }
  REQUIRE(records.size() > 100);
  const PairList own{first.data(), second.data(), first.size()};
  const PairList strided{&records[0].i, &records[0].j, records.size(), 2};
  const PairProperties<T> props{T(1.1e11), T(4.2e10), T(2.5e-4), T(1e-5)};
  const Law law{};
  const auto c = law.coefficients(props, 0.7, 0.7, 0.3);
  pair_history_t<Law, T> h_store(own.size), h_aos(own.size), h_soa(own.size);
  auto aos_view = view(aos);
  auto soa_view = view(soa);
  for (int step = 0; step < 3; ++step) {
    store.clear_forces();
    add_pair_forces<Lanes>(law, c, store, own, h_store, T(1e-7));
    add_pair_forces<Lanes>(law, c, aos_view, strided, h_aos, T(1e-7));
    add_pair_forces<Lanes>(law, c, soa_view, own, h_soa, T(1e-7));
  }
  // Forces accumulated over the 3 steps on the host sides; the store holds the last step only.
  // Run one more step from cleared accumulators for a like-for-like comparison.
  for (auto& g : aos)
    for (int q = 0; q < 3; ++q) g.force[q] = g.torque[q] = T(0);
  for (auto* v : {&soa.fx, &soa.fy, &soa.fz, &soa.tx, &soa.ty, &soa.tz}) v->assign(n, T(0));
  store.clear_forces();
  add_pair_forces<Lanes>(law, c, store, own, h_store, T(1e-7));
  add_pair_forces<Lanes>(law, c, aos_view, strided, h_aos, T(1e-7));
  add_pair_forces<Lanes>(law, c, soa_view, own, h_soa, T(1e-7));

  T fscale = 0, tscale = 0;
  for (int p = 0; p < n; ++p)
    fscale = std::max(fscale, store.force[p].norm()), tscale = std::max(tscale, store.torque[p].norm());
  REQUIRE(fscale > 0);
  REQUIRE(tscale > 0);
  // Same formula, same order of sums; only the compiler's FMA choices may differ per adaptor.
  const T tol = T(8) * std::numeric_limits<T>::epsilon();
  std::size_t touching = 0;
  for (int p = 0; p < n; ++p) {
    const T sf[3] = {soa.fx[p], soa.fy[p], soa.fz[p]}, st[3] = {soa.tx[p], soa.ty[p], soa.tz[p]};
    for (int q = 0; q < 3; ++q) {
      CHECK(std::abs(aos[p].force[q] - store.force.component(q)[p]) <= tol * fscale);
      CHECK(std::abs(aos[p].torque[q] - store.torque.component(q)[p]) <= tol * tscale);
      CHECK(std::abs(sf[q] - store.force.component(q)[p]) <= tol * fscale);
      CHECK(std::abs(st[q] - store.torque.component(q)[p]) <= tol * tscale);
    }
    CHECK(aos[p].tag == p);  // host data untouched
  }
  for (std::size_t k = 0; k < own.size; ++k) {
    const auto a = h_store.get(k).spring, b = h_aos.get(k).spring;
    touching += a.x != T(0);
    const T s = std::max({std::abs(a.x), std::abs(a.y), std::abs(a.z), T(1e-30)});
    CHECK(std::abs(a.x - b.x) <= T(64) * std::numeric_limits<T>::epsilon() * s);
    CHECK(std::abs(a.z - b.z) <= T(64) * std::numeric_limits<T>::epsilon() * s);
  }
  CHECK(touching > 20);
  CHECK(touching < own.size);
}

}  // namespace

TEST_CASE("host array-of-structs and structure-of-arrays give the store's forces") {
  check_host_layouts<double, simd_lanes<>>();
  check_host_layouts<double, scalar_lanes>();
  check_host_layouts<float, simd_lanes<>>();
  check_host_layouts<float, scalar_lanes>();
}

TEST_CASE("ParticleAccess models") {
  static_assert(ParticleAccess<StoreAccess<double>>);
  static_assert(ParticleAccess<StridedParticles<double>>);
  static_assert(HasSoaArrays<StoreAccess<float>>);
  static_assert(!HasSoaArrays<StridedParticles<float>>);
  static_assert(!ParticleAccess<ParticleStore<double>>);  // used through StoreAccess
  CHECK(true);
}
