// Shared by the tests of contact/pair_loop.hpp (tests/contact/test_pair_loop_*.cpp): scenes,
// the independent per-pair reference, the scaled-ulp comparison and the test bodies, each a
// function template over a Case<T, Law>. Each test file runs them for its own laws, so the
// files compile in parallel and no file instantiates every law.
//
// Agreement bound. The overlap delta = r_i + r_j - |x_i - x_j| cancels: one ulp of the distance
// is (r_i + r_j) / delta ulps of delta, whatever the code. The bound is therefore stated in ulps
// scaled by that condition number c = 1 + (r_i + r_j) / delta, per pair and vector:
//     |F_simd - F_scalar|_inf <= B c eps |F_scalar|_inf   (same for torques and history springs)
// with B = 4 for normal-only laws and B = 64 for Mindlin over 4 steps of history (its tangential
// velocity v - (v.n) n cancels too, and the Coulomb switch amplifies). Printed as "max scaled
// ulp". Both paths make the same contact test with the same roundings (the AVX-512 loop's vector
// test included) and the same relative position and velocity, so the differences come from the
// compiler's FMA contraction inside the law and, in the AVX-512 loop, from the order of the sums
// (per particle rows, then added).
// The scalar loop is checked against the reference (Eigen, binary_impact.hpp's kinematics) to
// 64 c eps.
#pragma once

#include <doctest/doctest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "peendem/contact/pair_loop.hpp"
#include "peendem/core/material.hpp"

namespace pair_loop_test {

using namespace peendem;


using LinearMindlin = ContactLaw<LinearNormal, TsujiDamping, MindlinTangential>;

template <class T_, class Law_>
struct Case {
  using T = T_;
  using Law = Law_;
};
template <class T>
PairProperties<T> steel_pair() {
  // Two 1 mm steel shots: E* = E / (2 (1 - nu^2)), G* = G / (2 (2 - nu)), R* = R/2, m* = m/2.
  const double E = 200e9, nu = 0.3, G = E / (2 * (1 + nu)), R = 1e-3, m = 7800 * 4.18879e-9;
  return {T(E / (2 * (1 - nu * nu))), T(G / (2 * (2 - nu))), T(R / 2), T(m / 2)};
}

template <class Law, class T>
ContactCoefficients<T> steel_coefficients() {
  Law law{};
  return law.coefficients(steel_pair<T>(), 0.7, 0.6, 0.3);
}

/// Random spheres in a small box, so that many pairs overlap, with all pairs within the
/// interaction range plus a skin found by brute force (i < j, i-major).
template <class T>
struct Scene {
  ParticleStore<T> store;
  std::vector<std::uint32_t> first, second;
  PairList pairs() const { return {first.data(), second.data(), first.size()}; }
};

template <class T>
Scene<T> random_scene(int n, unsigned seed, double box = 4e-3) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  Scene<T> s;
  for (int p = 0; p < n; ++p) {
    ParticleInit<T> init;
    init.radius = T(0.5e-3 * (0.8 + 0.4 * u(rng)));
    init.mass = T(7800 * 4.18879 * std::pow(double(init.radius), 3));
    for (int c = 0; c < 3; ++c) {
      init.position[c] = T(box * u(rng));
      init.velocity[c] = T(2 * u(rng) - 1);
      init.angular_velocity[c] = T(400 * u(rng) - 200);
    }
    s.store.add(init);
  }
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const T range = s.store.radius(i) + s.store.radius(j) + T(0.2e-3);
      if ((s.store.position[i] - s.store.position[j]).norm() < range) {
        s.first.push_back(std::uint32_t(i));
        s.second.push_back(std::uint32_t(j));
      }
    }
  return s;
}

template <class Law>
constexpr double ulp_bound = Law::needs_history ? 64.0 : 4.0;

template <class T>
T eps() {
  return std::numeric_limits<T>::epsilon();
}

/// Condition number of each pair's overlap, 1 + (r_i + r_j) / delta (1 when not in contact).
template <class T>
std::vector<double> overlap_condition(const Scene<T>& s) {
  std::vector<double> c(s.first.size(), 1.0);
  for (std::size_t k = 0; k < c.size(); ++k) {
    const std::size_t i = s.first[k], j = s.second[k];
    const double sum = double(s.store.radius(i)) + double(s.store.radius(j));
    const double delta = sum - (s.store.position[i] - s.store.position[j]).template cast<double>().norm();
    if (delta > 0) c[k] = 1 + sum / delta;
  }
  return c;
}

/// Largest |a - b| over the components of each triple, in units of cond * eps * max|b| of it.
template <class T>
double ulp_of_triples(const aligned_vector<T> (&a)[3], const aligned_vector<T> (&b)[3],
                      const std::vector<double>& cond) {
  double worst = 0;
  for (std::size_t k = 0; k < a[0].size(); ++k) {
    double scale = 0, diff = 0;
    for (int c = 0; c < 3; ++c) {
      REQUIRE(std::isfinite(double(a[c][k])));
      scale = std::max(scale, std::abs(double(b[c][k])));
      diff = std::max(diff, std::abs(double(a[c][k]) - double(b[c][k])));
    }
    if (diff > 0)
      worst = std::max(worst, diff / (cond[k] * double(eps<T>()) * std::max(scale, 1e-300)));
  }
  return worst;
}

template <class Law, class T, class Lanes>
PairForces<T> forces_of(Scene<T>& s, pair_history_t<Law, T>& history, T dt) {
  PairForces<T> out;
  compute_pair_forces<Lanes>(Law{}, steel_coefficients<Law, T>(), s.store, s.pairs(), history, dt,
                             out);
  return out;
}

/// The per-pair reference: binary_impact.hpp's kinematics, with Eigen, calling the law directly.
template <class Law, class T>
struct Reference {
  using V = Eigen::Matrix<T, 3, 1>;
  V force, torque_i, torque_j;
  typename Law::template History<T> history;
};
template <class Law, class T>
Reference<Law, T> reference_pair(const ParticleStore<T>& st, std::size_t i, std::size_t j,
                                 typename Law::template History<T> history, T dt) {
  using V = Eigen::Matrix<T, 3, 1>;
  const V d = st.position[i] - st.position[j];
  const T dist = d.norm();
  const V n = dist > 0 ? V(d / dist) : V::UnitZ();
  const T overlap = st.radius(i) + st.radius(j) - dist;
  Reference<Law, T> r{V::Zero(), V::Zero(), V::Zero(), {}};
  if (overlap <= 0) return r;
  const T arm_i = st.radius(i) - overlap / 2, arm_j = st.radius(j) - overlap / 2;
  const V w_i = st.angular_velocity[i], w_j = st.angular_velocity[j];
  const V vrel = V(st.velocity[i] - st.velocity[j]) - (arm_i * w_i).cross(n) - (arm_j * w_j).cross(n);
  ContactKinematics<T> kin{overlap, {n.x(), n.y(), n.z()}, {vrel.x(), vrel.y(), vrel.z()}};
  const auto f = Law{}.evaluate(steel_coefficients<Law, T>(), kin, history, dt);
  r.force = V(f.total.x, f.total.y, f.total.z);
  const V nxft = n.cross(V(f.tangential.x, f.tangential.y, f.tangential.z));
  r.torque_i = -arm_i * nxft;
  r.torque_j = -arm_j * nxft;
  r.history = history;
  return r;
}


template <class C>
void batch_matches_scalar_and_reference() {
  using T = typename C::T;
  using Law = typename C::Law;
  auto s = random_scene<T>(120, 7);
  const std::size_t pairs = s.first.size();
  REQUIRE(pairs > 200);
  REQUIRE(pairs < 7140);  // at most 120 * 119 / 2 (also tells GCC 12's size warning the range)
  const T dt = T(2e-7);
  pair_history_t<Law, T> h_scalar(pairs), h_simd(pairs);
  std::vector<typename Law::template History<T>> h_ref(pairs);
  double worst = 0;
  std::size_t touching = 0;
  for (int step = 0; step < 4; ++step) {
    const auto scalar = forces_of<Law, T, scalar_lanes>(s, h_scalar, dt);
    const auto simd = forces_of<Law, T, simd_lanes<>>(s, h_simd, dt);
    const auto cond = overlap_condition(s);
    // Scalar against the independent reference: same operations on one pair, different code.
    for (std::size_t k = 0; k < s.first.size(); ++k) {
      const auto ref = reference_pair<Law, T>(s.store, s.first[k], s.second[k], h_ref[k], dt);
      h_ref[k] = ref.history;
      const T scale = T(cond[k]) * std::max(ref.force.norm(), T(1e-30));
      if (step == 0 && ref.force.norm() > 0) ++touching;
      for (int c = 0; c < 3; ++c) {
        CHECK(std::abs(scalar.force[c][k] - ref.force[c]) <= T(64) * eps<T>() * scale);
        const T tscale =
            T(cond[k]) * std::max(ref.torque_i.norm() + ref.torque_j.norm(), T(1e-30));
        CHECK(std::abs(scalar.torque_first[c][k] - ref.torque_i[c]) <= T(64) * eps<T>() * tscale);
        CHECK(std::abs(scalar.torque_second[c][k] - ref.torque_j[c]) <= T(64) * eps<T>() * tscale);
      }
    }
    worst = std::max({worst, ulp_of_triples(simd.force, scalar.force, cond),
                      ulp_of_triples(simd.torque_first, scalar.torque_first, cond),
                      ulp_of_triples(simd.torque_second, scalar.torque_second, cond)});
    if constexpr (Law::needs_history) {
      aligned_vector<T> a[3], b[3];
      for (int c = 0; c < 3; ++c) {
        a[c].assign(h_simd.slot(c), h_simd.slot(c) + s.first.size());
        b[c].assign(h_scalar.slot(c), h_scalar.slot(c) + s.first.size());
      }
      worst = std::max(worst, ulp_of_triples(a, b, cond));
    }
    // Move the particles a little so that the contacts (and springs) evolve.
    for (std::size_t p = 0; p < s.store.size(); ++p)
      s.store.position.set(p, s.store.position[p] + T(2e-6) * s.store.velocity[p]);
  }
  CHECK(touching > 50);
  CHECK(touching < s.first.size());  // some candidates are not in contact: masks exercised
  MESSAGE("max scaled ulp batch vs scalar: " << worst);
  CHECK(worst <= ulp_bound<Law>);
}


template <class C>
void accumulation_matches_pair_sums() {
  using T = typename C::T;
  using Law = typename C::Law;
  auto s = random_scene<T>(80, 11);
  auto t = s;  // same particles for the batch run
  const T dt = T(1e-7);
  pair_history_t<Law, T> h1(s.first.size()), h2(s.first.size()), h3(s.first.size());
  s.store.clear_forces();
  t.store.clear_forces();
  // The scalar path's accumulation in double only: in float it is the same text (compile time).
  constexpr bool scalar_add = std::is_same_v<T, double>;
  if constexpr (scalar_add)
    add_pair_forces<scalar_lanes>(Law{}, steel_coefficients<Law, T>(), s.store, s.pairs(), h1, dt);
  add_pair_forces<simd_lanes<>>(Law{}, steel_coefficients<Law, T>(), t.store, t.pairs(), h2, dt);
  // Independent sum of the per-pair results, in pair order.
  PairForces<T> pf;
  compute_pair_forces<scalar_lanes>(Law{}, steel_coefficients<Law, T>(), s.store, s.pairs(), h3,
                                    dt, pf);
  std::vector<Eigen::Matrix<T, 3, 1>> f(s.store.size(), Eigen::Matrix<T, 3, 1>::Zero()),
      tq = f;
  for (std::size_t k = 0; k < s.first.size(); ++k)
    for (int c = 0; c < 3; ++c) {
      f[s.first[k]][c] += pf.force[c][k];
      f[s.second[k]][c] -= pf.force[c][k];
      tq[s.first[k]][c] += pf.torque_first[c][k];
      tq[s.second[k]][c] += pf.torque_second[c][k];
    }
  T fscale = 0, tscale = 0;
  for (std::size_t p = 0; p < s.store.size(); ++p)
    fscale = std::max(fscale, f[p].norm()), tscale = std::max(tscale, tq[p].norm());
  REQUIRE(fscale > 0);
  // accumulate_pair_forces on the per-pair results makes the same sums in the same order (equal
  // up to FMA contraction, which the compiler may choose differently in the two instantiations).
  auto u = s;
  u.store.clear_forces();
  accumulate_pair_forces(u.pairs(), pf, u.store);
  for (std::size_t p = 0; p < s.store.size(); ++p) {
    if constexpr (scalar_add) {
      CHECK((s.store.force[p] - u.store.force[p]).norm() <= T(4) * eps<T>() * fscale);
      CHECK((s.store.torque[p] - u.store.torque[p]).norm() <= T(4) * eps<T>() * tscale);
      CHECK((s.store.force[p] - f[p]).norm() <= T(64) * eps<T>() * fscale);
      CHECK((s.store.torque[p] - tq[p]).norm() <= T(64) * eps<T>() * std::max(tscale, T(1e-30)));
    }
    CHECK((u.store.force[p] - f[p]).norm() <= T(64) * eps<T>() * fscale);
    CHECK((t.store.force[p] - f[p]).norm() <= T(64) * eps<T>() * fscale);
    CHECK((t.store.torque[p] - tq[p]).norm() <= T(64) * eps<T>() * std::max(tscale, T(1e-30)));
  }
  // Newton's third law: the total force vanishes.
  Eigen::Matrix<T, 3, 1> total = Eigen::Matrix<T, 3, 1>::Zero();
  for (std::size_t p = 0; p < t.store.size(); ++p) total += t.store.force[p];
  CHECK(total.norm() <= T(64) * eps<T>() * fscale * T(s.store.size()));
}


template <class C>
void tails_of_every_length() {
  using T = typename C::T;
  using Law = typename C::Law;
  constexpr std::size_t W = xsimd::batch<T>::size;
  auto full = random_scene<T>(120, 3);
  REQUIRE(full.first.size() >= 2 * W + 1);
  for (std::size_t count = 0; count <= 2 * W + 1; ++count) {
    Scene<T> s = full;
    s.first.resize(count);
    s.second.resize(count);
    pair_history_t<Law, T> h1(count), h2(count);
    // Non-zero history so the tail's load path is exercised.
    for (int q = 0; q < pair_history_t<Law, T>::slot_count; ++q)
      for (std::size_t k = 0; k < count; ++k)
        h1.slot(q)[k] = h2.slot(q)[k] = T(1e-7) * T(q + 1) * T(k % 3);
    const auto a = forces_of<Law, T, scalar_lanes>(s, h1, T(1e-7));
    const auto b = forces_of<Law, T, simd_lanes<>>(s, h2, T(1e-7));
    REQUIRE(b.size() == count);
    const auto cond = overlap_condition(s);
    CHECK(ulp_of_triples(b.force, a.force, cond) <= ulp_bound<Law>);
    CHECK(ulp_of_triples(b.torque_first, a.torque_first, cond) <= ulp_bound<Law>);
    // Accumulated: only particles named by the first `count` pairs receive force.
    std::vector<bool> named(s.store.size(), false);
    for (std::size_t k = 0; k < count; ++k) named[s.first[k]] = named[s.second[k]] = true;
    s.store.clear_forces();
    pair_history_t<Law, T> h3(count);
    add_pair_forces<simd_lanes<>>(Law{}, steel_coefficients<Law, T>(), s.store, s.pairs(), h3,
                                  T(1e-7));
    for (std::size_t p = 0; p < s.store.size(); ++p)
      if (!named[p]) CHECK(s.store.force[p].norm() == T(0));
  }
}


template <class C>
void edge_cases() {
  using T = typename C::T;
  using Law = typename C::Law;
  using V = Eigen::Matrix<T, 3, 1>;
  const T r = T(0.5);  // exactly representable, so the touch is exact
  ParticleStore<T> st;
  auto add = [&](V x, V v, V w) {
    ParticleInit<T> p;
    p.position = x, p.velocity = v, p.angular_velocity = w, p.radius = r, p.mass = T(1);
    st.add(p);
  };
  const V zero = V::Zero();
  // pair 0: gap of 0.25 (delta < 0)      pair 1: exactly touching (delta = 0)
  // pair 2: delta = 0.999 (centres 1e-3 apart)   pair 3: delta = 0.01 at rest
  // pair 4: coincident centres, moving            pair 5: coincident centres at rest
  add(V(0, 0, 0), V(1, 0, 0), V(0, 0, 5));
  add(V(1.25, 0, 0), zero, zero);
  add(V(10, 0, 0), V(0, 1, 0), zero);
  add(V(11, 0, 0), zero, V(3, 0, 0));
  add(V(20, 0, 0), V(0, 0, -1), zero);
  add(V(20, 0, T(0.001)), zero, V(0, 1, 0));
  add(V(30, 0, 0), zero, zero);
  add(V(30, 0, T(0.99)), zero, zero);
  add(V(40, 0, 0), V(0, 1, 2), V(1, 1, 1));
  add(V(40, 0, 0), zero, zero);
  add(V(50, 5, 5), zero, zero);
  add(V(50, 5, 5), zero, zero);
  std::vector<std::uint32_t> first{0, 2, 4, 6, 8, 10}, second{1, 3, 5, 7, 9, 11};
  const PairList pairs{first.data(), second.data(), first.size()};
  ContactCoefficients<T> c = Law{}.coefficients(PairProperties<T>{T(1e3), T(4e2), T(0.25), T(0.5)},
                                                0.7, 0.6, 0.3);
  for (int lanes = 0; lanes < 2; ++lanes) {
    pair_history_t<Law, T> h(pairs.size);
    for (int q = 0; q < pair_history_t<Law, T>::slot_count; ++q)
      for (std::size_t k = 0; k < 2; ++k) h.slot(q)[k] = T(0.01);  // stale springs, no contact
    PairForces<T> out;
    if (lanes == 0)
      compute_pair_forces<scalar_lanes>(Law{}, c, st, pairs, h, T(1e-3), out);
    else
      compute_pair_forces<simd_lanes<>>(Law{}, c, st, pairs, h, T(1e-3), out);
    for (std::size_t k = 0; k < pairs.size; ++k)
      for (int q = 0; q < 3; ++q) {
        CHECK(std::isfinite(out.force[q][k]));
        CHECK(std::isfinite(out.torque_first[q][k]));
        CHECK(std::isfinite(out.torque_second[q][k]));
      }
    // Not in contact: nothing, and the stale history is reset.
    for (int q = 0; q < 3; ++q) {
      CHECK(out.force[q][0] == T(0));
      CHECK(out.force[q][1] == T(0));
    }
    for (int q = 0; q < pair_history_t<Law, T>::slot_count; ++q) {
      CHECK(h.slot(q)[0] == T(0));
      CHECK(h.slot(q)[1] == T(0));
      for (std::size_t k = 2; k < pairs.size; ++k) CHECK(std::isfinite(h.slot(q)[k]));
    }
    // At rest with delta = 0.01 along +z: elastic closed form F = k delta^1.5 (or k delta).
    const T delta = T(1) - T(0.99);
    const T elastic = std::is_same_v<typename Law::normal_law, LinearNormal>
                          ? c.stiffness * delta
                          : c.stiffness * delta * std::sqrt(delta);
    CHECK(out.force[0][3] == T(0));
    CHECK(out.force[1][3] == T(0));
    CHECK(out.force[2][3] == doctest::Approx(-double(elastic)).epsilon(1e-4).scale(0));  // i below j
    // Coincident centres at rest: normal +z, delta = 1, F = k along +z on i.
    CHECK(out.force[2][5] == doctest::Approx(double(c.stiffness)).epsilon(1e-5).scale(0));
    CHECK(out.force[0][5] == T(0));
    // Huge overlap (delta = 0.999), i below j: finite and repulsive, along -z on i.
    CHECK(out.force[2][2] < T(0));
  }
}


template <class C>
void hardware_gathers_match() {
  using T = typename C::T;
  using Law = typename C::Law;
  using Gathered = simd_lanes<xsimd::default_arch, gather_mode::hardware>;
  auto s = random_scene<T>(100, 5);
  pair_history_t<Law, T> h1(s.first.size()), h2(s.first.size());
  for (int step = 0; step < 3; ++step) {
    const auto a = forces_of<Law, T, scalar_lanes>(s, h1, T(1e-7));
    const auto b = forces_of<Law, T, Gathered>(s, h2, T(1e-7));
    const auto cond = overlap_condition(s);
    CHECK(ulp_of_triples(b.force, a.force, cond) <= ulp_bound<Law>);
    CHECK(ulp_of_triples(b.torque_first, a.torque_first, cond) <= ulp_bound<Law>);
    CHECK(ulp_of_triples(b.torque_second, a.torque_second, cond) <= ulp_bound<Law>);
    for (std::size_t p = 0; p < s.store.size(); ++p)
      s.store.position.set(p, s.store.position[p] + T(2e-6) * s.store.velocity[p]);
  }
}


}  // namespace pair_loop_test

/// The four law-generic tests (reference, accumulation, tails, edge cases) for the given cases.
#define PAIR_LOOP_LAW_TESTS(...)                                                               \
  TEST_CASE_TEMPLATE("scalar loop matches the per-pair reference; batch matches scalar "       \
                     "(scaled ulp bound)",                                                     \
                     C, __VA_ARGS__) {                                                         \
    pair_loop_test::batch_matches_scalar_and_reference<C>();                                  \
  }                                                                                            \
  TEST_CASE_TEMPLATE("add_pair_forces accumulates the per-pair results, batch equal to scalar", \
                     C, __VA_ARGS__) {                                                         \
    pair_loop_test::accumulation_matches_pair_sums<C>();                                       \
  }                                                                                            \
  TEST_CASE_TEMPLATE("tails of every length 0 .. 2 lanes + 1", C, __VA_ARGS__) {               \
    pair_loop_test::tails_of_every_length<C>();                                                \
  }                                                                                            \
  TEST_CASE_TEMPLATE("edge cases: gap, exact touch, huge overlap, rest, coincident centres", C, \
                     __VA_ARGS__) {                                                            \
    pair_loop_test::edge_cases<C>();                                                           \
  }
