// Tests of contact/dispatch.hpp: the pair kernels compiled for other architectures (with
// -DPEENDEM_KERNEL_DISPATCH=ON: sse4.2 and avx2, by peendem_add_dispatched_kernels from this very
// file, see cmake/peendemDispatch.cmake) give the native build's forces, torques and springs to
// the scaled ulp bound of tests/support/pair_loop_cases.hpp, over 3 steps of history; the
// dispatched call runs the architecture the CPU flags name, bit for bit. With the option OFF the
// kernels are compiled here, for this file's own architecture, and the same checks run.
//
// This file is also the kernel source: compiled with PEENDEM_DISPATCH_ARCH defined, only the
// instantiations below are seen.
#if defined(PEENDEM_DISPATCH_ARCH) || !defined(PEENDEM_DISPATCH_ARCH_LIST)
#if !defined(PEENDEM_DISPATCH_ARCH)  // dispatch off: one kernel, this TU's architecture
#define PEENDEM_DISPATCH_ARCH xsimd::default_arch
#define PEENDEM_DISPATCH_ARCH_LIST xsimd::default_arch
#define PAIR_LOOP_DISPATCH_LOCAL 1
#endif
#include "peendem/contact/dispatch.hpp"
PEENDEM_DISPATCH_INSTANTIATE(peendem::HertzMindlinTsuji, double, peendem::StoreAccess<double>)
PEENDEM_DISPATCH_INSTANTIATE(peendem::HertzTsuji, float, peendem::StoreAccess<float>)
#endif

#if !defined(PEENDEM_DISPATCH_ARCH) || defined(PAIR_LOOP_DISPATCH_LOCAL)
#include "peendem/contact/dispatch.hpp"
#include "support/pair_loop_cases.hpp"

using namespace peendem;
using pair_loop_test::Case;

namespace {

template <class... Archs, class F>
void for_each_arch(xsimd::arch_list<Archs...>, F&& f) {
  (f(Archs{}), ...);
}

template <class T, class Law>
struct Run {
  pair_loop_test::Scene<T> scene;
  pair_history_t<Law, T> history;
};

/// The name xsimd::dispatch must pick, from the CPU feature bits (not the version numbers the
/// dispatcher compares).
template <class... Archs>
std::string expected_arch(xsimd::arch_list<Archs...>) {
  const auto cpu = xsimd::available_architectures();
  auto has = [&](auto arch) {
    using A = decltype(arch);
    if constexpr (std::is_same_v<A, arch_avx512>)
      return cpu.avx512bw && cpu.avx512dq && cpu.avx512cd && cpu.avx512f;
    else if constexpr (std::is_same_v<A, arch_avx2>)
      return bool(cpu.fma3_avx2);
    else if constexpr (std::is_same_v<A, arch_sse4_2>)
      return bool(cpu.sse4_2);
    else
      return true;  // sse2, or the native default_arch when dispatch is off
  };
  std::string name;
  ((name.empty() && has(Archs{}) ? (name = Archs::name(), 0) : 0), ...);
  return name;
}

template <class C>
void dispatched_equals_native() {
  using T = typename C::T;
  using Law = typename C::Law;
  const auto c = pair_loop_test::steel_coefficients<Law, T>();
  const T dt = T(2e-7);
  auto base = pair_loop_test::random_scene<T>(120, 9);
  const std::size_t pairs = base.first.size();
  REQUIRE(pairs > 200);

  Run<T, Law> native{base, pair_history_t<Law, T>(pairs)};
  std::vector<std::pair<std::string, Run<T, Law>>> archs;
  for_each_arch(dispatched_archs{}, [&](auto arch) {
    if (decltype(arch)::version() <= xsimd::available_architectures().best)
      archs.push_back({decltype(arch)::name(), {base, pair_history_t<Law, T>(pairs)}});
  });
  REQUIRE(!archs.empty());
  Run<T, Law> dispatched{base, pair_history_t<Law, T>(pairs)};
  MESSAGE("dispatched to " << std::string(dispatched_arch_name<dispatched_archs>()) << ", checked "
                           << archs.size() << " architecture(s)");
  CHECK(std::string(dispatched_arch_name<dispatched_archs>()) == expected_arch(dispatched_archs{}));

  for (int step = 0; step < 3; ++step) {
    native.scene.store.clear_forces();
    StoreAccess<T> a(native.scene.store);
    add_pair_forces<simd_lanes<>>(Law{}, c, a, native.scene.pairs(), native.history, dt);
    const auto cond = pair_loop_test::overlap_condition(native.scene);
    T fscale = 0, tscale = 0;
    for (std::size_t p = 0; p < base.store.size(); ++p)
      fscale = std::max(fscale, native.scene.store.force[p].norm()),
      tscale = std::max(tscale, native.scene.store.torque[p].norm());
    REQUIRE(fscale > 0);

    std::size_t index = 0;
    for_each_arch(dispatched_archs{}, [&](auto arch) {
      if (!(decltype(arch)::version() <= xsimd::available_architectures().best)) return;
      auto& run = archs[index++].second;
      run.scene.store.clear_forces();
      StoreAccess<T> b(run.scene.store);
      dispatched_kernel<Law, T, StoreAccess<T>>{}(arch, Law{}, c, b, run.scene.pairs(),
                                                  run.history, dt);
      for (std::size_t p = 0; p < base.store.size(); ++p) {
        CHECK((run.scene.store.force[p] - native.scene.store.force[p]).norm() <=
              T(64) * pair_loop_test::eps<T>() * fscale);
        CHECK((run.scene.store.torque[p] - native.scene.store.torque[p]).norm() <=
              T(64) * pair_loop_test::eps<T>() * std::max(tscale, T(1e-30)));
      }
      if constexpr (Law::needs_history) {
        aligned_vector<T> x[3], y[3];
        for (int q = 0; q < 3; ++q) {
          x[q].assign(run.history.slot(q), run.history.slot(q) + pairs);
          y[q].assign(native.history.slot(q), native.history.slot(q) + pairs);
        }
        CHECK(pair_loop_test::ulp_of_triples(x, y, cond) <= pair_loop_test::ulp_bound<Law>);
      }
    });

    // The dispatched call is the explicit call of the architecture it names, bit for bit.
    dispatched.scene.store.clear_forces();
    StoreAccess<T> d(dispatched.scene.store);
    add_pair_forces_dispatched<dispatched_archs>(Law{}, c, d, dispatched.scene.pairs(),
                                                 dispatched.history, dt);
    for (auto& [name, run] : archs)
      if (name == dispatched_arch_name<dispatched_archs>())
        for (std::size_t p = 0; p < base.store.size(); ++p) {
          CHECK(dispatched.scene.store.force[p] == run.scene.store.force[p]);
          CHECK(dispatched.scene.store.torque[p] == run.scene.store.torque[p]);
        }

    // Move the particles so that contacts and springs evolve (same in every run).
    for (auto* s : {&native.scene, &dispatched.scene}) {
      for (std::size_t p = 0; p < s->store.size(); ++p)
        s->store.position.set(p, s->store.position[p] + T(2e-6) * s->store.velocity[p]);
    }
    for (auto& [name, run] : archs)
      for (std::size_t p = 0; p < run.scene.store.size(); ++p)
        run.scene.store.position.set(p, run.scene.store.position[p] +
                                            T(2e-6) * run.scene.store.velocity[p]);
  }
}

}  // namespace

TEST_CASE_TEMPLATE("dispatched kernels give the native results", C,
                   Case<double, HertzMindlinTsuji>, Case<float, HertzTsuji>) {
  dispatched_equals_native<C>();
}

TEST_CASE("dispatched call checks the history size before the noexcept dispatcher") {
  ParticleStore<double> st;
  StoreAccess<double> a(st);
  std::vector<std::uint32_t> i{0}, j{1};
  pair_history_t<HertzMindlinTsuji, double> h(3);
  const auto c = pair_loop_test::steel_coefficients<HertzMindlinTsuji, double>();
  CHECK_THROWS_AS(add_pair_forces_dispatched<dispatched_archs>(
                      HertzMindlinTsuji{}, c, a, PairList{i.data(), j.data(), 1}, h, 1e-7),
                  peendem::invalid_argument);
}
#endif
