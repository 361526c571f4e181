// bench_contact_kernels: peendem's pair-force loop (contact/pair_loop.hpp), scalar and SIMD,
// for Hertz, Hertz + Tsuji damping and Hertz-Mindlin with history, over a dense random packing
// (packing.hpp: ~8 candidate pairs and ~6 contacts per particle) at 1e3 .. 1e6 particles, float
// and double; the machine's own limits (FMA throughput, triad bandwidth); and each kernel's
// fraction of its roofline bound. Results and the command: RESULTS.md.
//
// Names: BM_<kernel>_<scalar|simd><T>/<particles>; the scalar and SIMD variants of a kernel
// differ only in that word (both run the same contact-list machinery); BM_<kernel>_plain_scalar
// is a plain per-pair loop over the same pairs and the same law text, for an honest ratio. Counters: pairs_per_s (candidate pairs per second), time_per_pair,
// roofline (bound time / measured time, 1 = at the bound) and the hand counts flops_per_pair,
// bytes_per_pair used for it.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <map>
#include <utility>
#include <memory>
#include <numbers>
#include <numeric>
#include <random>
#include <vector>
#include <xsimd/xsimd.hpp>

#include "packing.hpp"
#include "peendem/contact/pair_loop.hpp"
#ifdef PEENDEM_DISPATCH_ARCH_LIST
#include "peendem/contact/dispatch.hpp"
#endif
#include "peendem/core/material.hpp"
#include "peendem/integrate/binary_impact.hpp"

using namespace peendem;

namespace {

/// CPU time of this thread (as Google Benchmark's default timing), so the roofline fraction
/// agrees with time_per_pair on a machine shared with other work.
struct clock_type {
  using duration = std::chrono::nanoseconds;
  using time_point = std::chrono::time_point<clock_type, duration>;
  static time_point now() noexcept {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return time_point(duration(std::int64_t(t.tv_sec) * 1000000000 + t.tv_nsec));
  }
};

// ---------------------------------------------------------------------------------------------
// Machine limits

/// FMA throughput of one core in flop/s (an FMA counts 2): 16 independent chains of batches.
template <class T>
double fma_kernel(long rounds) {
  using B = xsimd::batch<T>;
  constexpr int chains = 16;  // > latency x ports (4 x 2) so the FMA units never wait
  B acc[chains];
  for (int c = 0; c < chains; ++c) acc[c] = B(T(1) + T(c) * T(1e-3));
  const B m(T(0.999999)), a(T(1e-7));
  for (long r = 0; r < rounds; ++r)
    for (int c = 0; c < chains; ++c) acc[c] = xsimd::fma(acc[c], m, a);
  B sum(T(0));
  for (int c = 0; c < chains; ++c) sum += acc[c];
  benchmark::DoNotOptimize(sum);
  return 2.0 * chains * B::size * double(rounds);
}

/// Triad a = b + s c over arrays much larger than the caches; bytes counted as STREAM does
/// (24 B per element for double: two reads, one write).
struct Triad {
  std::vector<double> a, b, c;
  explicit Triad(std::size_t n) : a(n, 0.0), b(n, 1.0), c(n, 2.0) {}
  double run() {
    const double s = 3.0;
    double* __restrict pa = a.data();
    const double* __restrict pb = b.data();
    const double* __restrict pc = c.data();
    for (std::size_t i = 0; i < a.size(); ++i) pa[i] = pb[i] + s * pc[i];
    benchmark::DoNotOptimize(pa);
    benchmark::ClobberMemory();
    return 24.0 * double(a.size());
  }
};
constexpr std::size_t triad_elements = std::size_t(1) << 24;  // 3 x 128 MiB

struct MachineLimits {
  double flops_double = 0, flops_float = 0, bytes_per_s = 0;
};

/// Measured once (best of a few short runs) for the roofline counters.
const MachineLimits& machine_limits() {
  static const MachineLimits limits = [] {
    MachineLimits m;
    auto best_rate = [](auto&& work, int repeats) {
      double best = 0;
      for (int r = 0; r < repeats; ++r) {
        const auto t0 = clock_type::now();
        const double amount = work();
        const double s = std::chrono::duration<double>(clock_type::now() - t0).count();
        best = std::max(best, amount / s);
      }
      return best;
    };
    m.flops_double = best_rate([] { return fma_kernel<double>(2'000'000); }, 5);
    m.flops_float = best_rate([] { return fma_kernel<float>(2'000'000); }, 5);
    Triad triad(triad_elements);
    m.bytes_per_s = best_rate([&] { return triad.run(); }, 5);
    return m;
  }();
  return limits;
}

template <class T>
void BM_machine_fma(benchmark::State& state) {
  double flops = 0;
  for (auto _ : state) flops += fma_kernel<T>(1'000'000);
  state.counters["flops"] = benchmark::Counter(flops, benchmark::Counter::kIsRate);
}
BENCHMARK_TEMPLATE(BM_machine_fma, double);
BENCHMARK_TEMPLATE(BM_machine_fma, float);

void BM_machine_triad(benchmark::State& state) {
  Triad triad(triad_elements);
  double bytes = 0;
  for (auto _ : state) bytes += triad.run();
  state.counters["bytes_per_s"] = benchmark::Counter(bytes, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_machine_triad)->Unit(benchmark::kMillisecond);

// ---------------------------------------------------------------------------------------------
// Scenes

template <class T>
struct Scene {
  ParticleStore<T> store;
  std::vector<std::uint32_t> first, second;
  std::size_t contacts = 0;
  ContactCoefficients<T> hertz, tsuji, mindlin;
  PairList pairs() const { return {first.data(), second.data(), first.size()}; }
};

/// Which packing a benchmark runs on (packing.hpp): the standard one (39 % of candidates in
/// contact) or the one with exactly a third in contact, the fraction issue 4's reference states.
enum class PackingKind { standard, third };

/// Steel shots of 1 mm diameter, random velocities (|v_c| <= 1 m/s) and spins (<= 100 rad/s).
template <class T>
Scene<T>& scene(std::size_t n, PackingKind kind = PackingKind::standard) {
  static std::map<std::pair<std::size_t, PackingKind>, std::unique_ptr<Scene<T>>> cache;
  auto& slot = cache[{n, kind}];
  if (slot) return *slot;
  slot = std::make_unique<Scene<T>>();
  Scene<T>& s = *slot;
  const auto packing = kind == PackingKind::third ? contact_bench::reference_third_packing(n)
                                                  : contact_bench::dense_random_packing(n);
  const auto steel = Material<double>::steel();
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1, 1);
  s.store.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    ParticleInit<T> p;
    p.position = {T(packing.x[i]), T(packing.y[i]), T(packing.z[i])};
    p.velocity = {T(u(rng)), T(u(rng)), T(u(rng))};
    p.angular_velocity = {T(100 * u(rng)), T(100 * u(rng)), T(100 * u(rng))};
    p.radius = T(packing.radius[i]);
    p.mass = T(sphere_mass(packing.radius[i], steel.density()));
    s.store.add(p);
  }
  s.first = packing.first;
  s.second = packing.second;
  s.contacts = packing.contacts;
  const double r = 0.5e-3, m = sphere_mass(r, steel.density());
  const auto props = sphere_sphere(steel, r, m, steel, r, m);
  const PairProperties<T> p{T(props.effective_youngs_modulus), T(props.effective_shear_modulus),
                            T(props.effective_radius), T(props.effective_mass)};
  s.hertz = HertzElastic{}.coefficients(p, 1.0, 1.0, 0.0);
  s.tsuji = HertzTsuji{}.coefficients(p, 0.7, 1.0, 0.0);
  s.mindlin = HertzMindlinTsuji{}.coefficients(p, 0.7, 0.7, 0.3);
  return s;
}

// ---------------------------------------------------------------------------------------------
// Hand counts per candidate pair (all lanes are evaluated; masking does not save work).
// Flops: add, sub, mul = 1, FMA = 2, sqrt and div = 1 each (they cost far more on every core:
// the roofline here is optimistic for the laws with many of them).
//   kinematics  d = x_i - x_j 3, |d|^2 5, sqrt 1, 1/|d| 1, n 3, delta 2           = 15
//   hertz       v-free approach -(v.n) 6, sqrt 1, k delta sqrt(delta) 2, F n 3     = 12 -> 27
//   tsuji       + v_i - v_j 3, delta^(1/4) 2, alpha scale v_n 3, sum 1             = +9 -> 36
//   mindlin     arms 4, a_i w_i + a_j w_j 9, x n 9, v - 3                         = +25
//               tangential: v_t 6, |s|^2 5, s.n 5, s - (s.n) n 6, |s'|^2 5,
//               keep 2, keep s + dt v_t 9, S_t 2, damping 3, f 9, |f|^2 5,
//               limit 2, scale 2, scale f 3, 1/S_t 1, slid spring 9, total 3    = 77
//               torques: n x F_t 9, two arms x 3 + negation 3 x 2               = 15 -> 153
// Bytes: what a pass over the list must move at least, with each particle's data read once per
// pass and its force (and torque) read and written once (perfect reuse within the pass):
//   pair indices 2 x 4 B; per particle sizeof(T) x (x 3 + r 1 + f 6 [+ v 3] [+ w 3 + torque 6]),
//   divided by the pairs per particle; Mindlin history 3 x sizeof(T) read + written per pair.
struct KernelCost {
  double flops;
  int particle_words;  ///< numbers of type T moved per particle per pass
  int history_words;   ///< numbers of type T moved per pair per pass
};
constexpr KernelCost hertz_cost{27, 10, 0};
constexpr KernelCost tsuji_cost{36, 13, 0};
constexpr KernelCost mindlin_cost{153, 22, 6};

template <class T>
void set_counters(benchmark::State& state, const Scene<T>& s, const KernelCost& cost,
                  double seconds, double passes) {
  const double pairs = double(s.first.size()), particles = double(s.store.size());
  const double bytes = 8.0 + double(sizeof(T)) * (cost.particle_words * particles / pairs +
                                                  cost.history_words);
  const auto& m = machine_limits();
  const double peak = sizeof(T) == 8 ? m.flops_double : m.flops_float;
  const double bound = std::max(cost.flops / peak, bytes / m.bytes_per_s);  // s per pair
  const double measured = seconds / (passes * pairs);
  using C = benchmark::Counter;
  state.counters["pairs_per_s"] = C(pairs, C::kIsIterationInvariantRate);
  state.counters["time_per_pair"] = C(pairs, C::kIsIterationInvariantRate | C::kInvert);
  state.counters["roofline"] = bound / measured;
  state.counters["flops_per_pair"] = cost.flops;
  state.counters["bytes_per_pair"] = bytes;
  state.counters["contact_frac"] = double(s.contacts) / pairs;
}

// ---------------------------------------------------------------------------------------------
// Kernels

template <class Law, class Lanes, class T>
void run_law(benchmark::State& state, const ContactCoefficients<T> Scene<T>::*coefficients,
             const KernelCost& cost, PackingKind kind = PackingKind::standard) {
  auto& s = scene<T>(std::size_t(state.range(0)), kind);
  const Law law{};
  pair_history_t<Law, T> history(s.first.size());
  const T dt = T(1e-8);
  StoreAccess<T> access(s.store);
  s.store.clear_forces();
  const auto t0 = clock_type::now();
  for (auto _ : state) {
    if constexpr (Law::needs_history)
      add_pair_forces<Lanes>(law, s.*coefficients, access, s.pairs(), history, dt);
    else
      add_pair_forces<Lanes>(law, s.*coefficients, access, s.pairs(), dt);
    benchmark::ClobberMemory();
  }
  const double seconds = std::chrono::duration<double>(clock_type::now() - t0).count();
  set_counters(state, s, cost, seconds, double(state.iterations()));
}

template <class T>
void BM_hertz_scalar(benchmark::State& st) {
  run_law<HertzElastic, scalar_lanes, T>(st, &Scene<T>::hertz, hertz_cost);
}
template <class T>
void BM_hertz_simd(benchmark::State& st) {
  run_law<HertzElastic, simd_lanes<>, T>(st, &Scene<T>::hertz, hertz_cost);
}
template <class T>
void BM_hertz_tsuji_scalar(benchmark::State& st) {
  run_law<HertzTsuji, scalar_lanes, T>(st, &Scene<T>::tsuji, tsuji_cost);
}
template <class T>
void BM_hertz_tsuji_simd(benchmark::State& st) {
  run_law<HertzTsuji, simd_lanes<>, T>(st, &Scene<T>::tsuji, tsuji_cost);
}
template <class T>
void BM_hertz_mindlin_scalar(benchmark::State& st) {
  run_law<HertzMindlinTsuji, scalar_lanes, T>(st, &Scene<T>::mindlin, mindlin_cost);
}
template <class T>
void BM_hertz_mindlin_simd(benchmark::State& st) {
  run_law<HertzMindlinTsuji, simd_lanes<>, T>(st, &Scene<T>::mindlin, mindlin_cost);
}

/// The same kernels on the packing with a third of the candidates in contact (PackingKind).
template <class T>
void BM_hertz_tsuji_third_scalar(benchmark::State& st) {
  run_law<HertzTsuji, scalar_lanes, T>(st, &Scene<T>::tsuji, tsuji_cost, PackingKind::third);
}
template <class T>
void BM_hertz_tsuji_third_simd(benchmark::State& st) {
  run_law<HertzTsuji, simd_lanes<>, T>(st, &Scene<T>::tsuji, tsuji_cost, PackingKind::third);
}
template <class T>
void BM_hertz_mindlin_third_scalar(benchmark::State& st) {
  run_law<HertzMindlinTsuji, scalar_lanes, T>(st, &Scene<T>::mindlin, mindlin_cost,
                                              PackingKind::third);
}
template <class T>
void BM_hertz_mindlin_third_simd(benchmark::State& st) {
  run_law<HertzMindlinTsuji, simd_lanes<>, T>(st, &Scene<T>::mindlin, mindlin_cost,
                                              PackingKind::third);
}

/// The plain scalar loop over the same pairs, for an honest SIMD/scalar ratio: one pair at a
/// time, a branch on contact, the law's own formula (detail::pair_block<T>, the text the pair
/// loop instantiates), each result added to both particles at once. No contact list, no lane
/// buffers: what a straightforward per-pair loop costs.
template <class Law, class T>
void run_plain(benchmark::State& state, const ContactCoefficients<T> Scene<T>::*coefficients,
               const KernelCost& cost) {
  auto& s = scene<T>(std::size_t(state.range(0)));
  const Law law{};
  const auto c = s.*coefficients;
  pair_history_t<Law, T> history(s.first.size());
  const T dt = T(1e-8);
  StoreAccess<T> p(s.store);
  s.store.clear_forces();
  using slots = HistorySlots<typename Law::tangential_law>;
  constexpr int hs = Law::needs_history ? slots::count : 0;
  const std::uint32_t* first = s.first.data();
  const std::uint32_t* second = s.second.data();
  const std::size_t n = s.first.size();
  const auto t0 = clock_type::now();
  for (auto _ : state) {
    for (std::size_t k = 0; k < n; ++k) {
      const std::uint32_t i = first[k], j = second[k];
      detail::RelativeLanes<T> in;
      in.d = p.position(i) - p.position(j);
      in.ri = p.radius(i), in.rj = p.radius(j);
      if (!(detail::pair_contact_measure(in.d, in.ri, in.rj) > T(0))) {
        for (int q = 0; q < hs; ++q) history.slot(q)[k] = T(0);
        continue;
      }
      in.dv = p.velocity(i) - p.velocity(j);
      in.wi = p.angular_velocity(i), in.wj = p.angular_velocity(j);
      typename Law::template History<T> h{};
      if constexpr (hs > 0) h = history.get(k);
      detail::BlockOutput<T, 1> out;
      detail::pair_block<T>(law, c, in, h, dt, out);
      if constexpr (hs > 0) {
        T v[hs];
        slots::to_slots(h, v);
        for (int q = 0; q < hs; ++q) history.slot(q)[k] = v[q];
      }
      const Vec3<T> f{out.force[0][0], out.force[1][0], out.force[2][0]};
      p.add_force(i, f), p.add_force(j, -f);
      if constexpr (detail::law_needs<Law>::tangential) {
        p.add_torque(i, {out.torque_i[0][0], out.torque_i[1][0], out.torque_i[2][0]});
        p.add_torque(j, {out.torque_j[0][0], out.torque_j[1][0], out.torque_j[2][0]});
      }
    }
    benchmark::ClobberMemory();
  }
  const double seconds = std::chrono::duration<double>(clock_type::now() - t0).count();
  set_counters(state, s, cost, seconds, double(state.iterations()));
}
template <class T>
void BM_hertz_plain_scalar(benchmark::State& st) {
  run_plain<HertzElastic, T>(st, &Scene<T>::hertz, hertz_cost);
}
template <class T>
void BM_hertz_tsuji_plain_scalar(benchmark::State& st) {
  run_plain<HertzTsuji, T>(st, &Scene<T>::tsuji, tsuji_cost);
}
template <class T>
void BM_hertz_mindlin_plain_scalar(benchmark::State& st) {
  run_plain<HertzMindlinTsuji, T>(st, &Scene<T>::mindlin, mindlin_cost);
}

/// Gather alternative: the hardware gather instruction instead of scalar loads.
template <class T>
void BM_hertz_tsuji_simd_hwgather(benchmark::State& st) {
  run_law<HertzTsuji, simd_lanes<xsimd::default_arch, gather_mode::hardware>, T>(
      st, &Scene<T>::tsuji, tsuji_cost);
}
template <class T>
void BM_hertz_mindlin_simd_hwgather(benchmark::State& st) {
  run_law<HertzMindlinTsuji, simd_lanes<xsimd::default_arch, gather_mode::hardware>, T>(
      st, &Scene<T>::mindlin, mindlin_cost);
}

/// Accumulation alternative: SIMD per-pair results into a per-pair buffer, then one scalar pass
/// in pair order (compute_pair_forces + accumulate_pair_forces).
template <class T>
void BM_hertz_tsuji_simd_buffered(benchmark::State& state) {
  auto& s = scene<T>(std::size_t(state.range(0)));
  pair_history_t<HertzTsuji, T> none(s.first.size());
  PairForces<T> out;
  out.resize(s.first.size());
  StoreAccess<T> access(s.store);
  const auto t0 = clock_type::now();
  for (auto _ : state) {
    compute_pair_forces(HertzTsuji{}, s.tsuji, access, s.pairs(), none, T(0), out);
    accumulate_pair_forces(s.pairs(), out, access, false);
    benchmark::ClobberMemory();
  }
  const double seconds = std::chrono::duration<double>(clock_type::now() - t0).count();
  set_counters(state, s, tsuji_cost, seconds, double(state.iterations()));
}

/// Pair order: the same list randomly permuted (i-major order lost).
template <class T>
void BM_hertz_tsuji_simd_shuffled(benchmark::State& state) {
  auto& s = scene<T>(std::size_t(state.range(0)));
  std::vector<std::uint32_t> perm(s.first.size());
  std::iota(perm.begin(), perm.end(), 0u);
  std::shuffle(perm.begin(), perm.end(), std::mt19937(7));
  std::vector<std::uint32_t> first(perm.size()), second(perm.size());
  for (std::size_t k = 0; k < perm.size(); ++k)
    first[k] = s.first[perm[k]], second[k] = s.second[perm[k]];
  const PairList pairs{first.data(), second.data(), first.size()};
  StoreAccess<T> access(s.store);
  const auto t0 = clock_type::now();
  for (auto _ : state) {
    add_pair_forces(HertzTsuji{}, s.tsuji, access, pairs, T(0));
    benchmark::ClobberMemory();
  }
  const double seconds = std::chrono::duration<double>(clock_type::now() - t0).count();
  set_counters(state, s, tsuji_cost, seconds, double(state.iterations()));
}

/// The same physics as BM_hertz_tsuji_scalar written by hand on raw arrays: the policy-composed
/// loop should cost nothing over it.
template <class T>
void BM_hertz_tsuji_handwritten(benchmark::State& state) {
  auto& s = scene<T>(std::size_t(state.range(0)));
  const auto c = s.tsuji;
  const T* x = s.store.position.x();
  const T* y = s.store.position.y();
  const T* z = s.store.position.z();
  const T* vx = s.store.velocity.x();
  const T* vy = s.store.velocity.y();
  const T* vz = s.store.velocity.z();
  const T* r = s.store.radius();
  T* fx = s.store.force.x();
  T* fy = s.store.force.y();
  T* fz = s.store.force.z();
  const std::uint32_t* first = s.first.data();
  const std::uint32_t* second = s.second.data();
  const std::size_t n = s.first.size();
  const auto t0 = clock_type::now();
  for (auto _ : state) {
    for (std::size_t k = 0; k < n; ++k) {
      const std::uint32_t i = first[k], j = second[k];
      const T dx = x[i] - x[j], dy = y[i] - y[j], dz = z[i] - z[j];
      const T dist = std::sqrt(dx * dx + dy * dy + dz * dz);
      const T delta = r[i] + r[j] - dist;
      if (!(delta > T(0))) continue;
      const T inv = dist > T(0) ? T(1) / dist : T(0);
      const T nx = dist > T(0) ? dx * inv : T(0), ny = dy * inv,
              nz = dist > T(0) ? dz * inv : T(1);
      const T approach = -((vx[i] - vx[j]) * nx + (vy[i] - vy[j]) * ny + (vz[i] - vz[j]) * nz);
      const T sq = std::sqrt(delta);
      const T fn = c.stiffness * delta * sq +
                   c.normal_damping * c.sqrt_mass_stiffness * std::sqrt(sq) * approach;
      fx[i] += fn * nx, fy[i] += fn * ny, fz[i] += fn * nz;
      fx[j] -= fn * nx, fy[j] -= fn * ny, fz[j] -= fn * nz;
    }
    benchmark::ClobberMemory();
  }
  const double seconds = std::chrono::duration<double>(clock_type::now() - t0).count();
  set_counters(state, s, tsuji_cost, seconds, double(state.iterations()));
}

#ifdef PEENDEM_DISPATCH_ARCH_LIST
/// The same SIMD loop, compiled for sse4.2, avx2 and avx512 in separate translation units
/// (kernels.cpp) and picked at run time by xsimd::dispatch (contact/dispatch.hpp).
template <class Law, class T>
void run_dispatched(benchmark::State& state, const ContactCoefficients<T> Scene<T>::*coefficients,
                    const KernelCost& cost) {
  auto& s = scene<T>(std::size_t(state.range(0)));
  pair_history_t<Law, T> history(s.first.size());
  StoreAccess<T> access(s.store);
  s.store.clear_forces();
  state.SetLabel(dispatched_arch_name<dispatched_archs>());
  const auto t0 = clock_type::now();
  for (auto _ : state) {
    add_pair_forces_dispatched<dispatched_archs>(Law{}, s.*coefficients, access, s.pairs(),
                                                 history, T(1e-8));
    benchmark::ClobberMemory();
  }
  const double seconds = std::chrono::duration<double>(clock_type::now() - t0).count();
  set_counters(state, s, cost, seconds, double(state.iterations()));
}
template <class T>
void BM_hertz_simd_dispatched(benchmark::State& st) {
  run_dispatched<HertzElastic, T>(st, &Scene<T>::hertz, hertz_cost);
}
template <class T>
void BM_hertz_tsuji_simd_dispatched(benchmark::State& st) {
  run_dispatched<HertzTsuji, T>(st, &Scene<T>::tsuji, tsuji_cost);
}
template <class T>
void BM_hertz_mindlin_simd_dispatched(benchmark::State& st) {
  run_dispatched<HertzMindlinTsuji, T>(st, &Scene<T>::mindlin, mindlin_cost);
}
BENCHMARK_TEMPLATE(BM_hertz_simd_dispatched, double)->Arg(10000)->Arg(100000);
BENCHMARK_TEMPLATE(BM_hertz_tsuji_simd_dispatched, double)->Arg(10000)->Arg(100000);
BENCHMARK_TEMPLATE(BM_hertz_mindlin_simd_dispatched, double)->Arg(10000)->Arg(100000);
BENCHMARK_TEMPLATE(BM_hertz_tsuji_simd_dispatched, float)->Arg(10000)->Arg(100000);
BENCHMARK_TEMPLATE(BM_hertz_mindlin_simd_dispatched, float)->Arg(10000)->Arg(100000);
#endif

#define PEENDEM_SIZES ->Arg(1000)->Arg(10000)->Arg(100000)->Arg(1000000)
#define PEENDEM_KERNEL(name)                               \
  BENCHMARK_TEMPLATE(name, double) PEENDEM_SIZES;          \
  BENCHMARK_TEMPLATE(name, float) PEENDEM_SIZES;

PEENDEM_KERNEL(BM_hertz_scalar)
PEENDEM_KERNEL(BM_hertz_simd)
PEENDEM_KERNEL(BM_hertz_tsuji_scalar)
PEENDEM_KERNEL(BM_hertz_tsuji_simd)
PEENDEM_KERNEL(BM_hertz_mindlin_scalar)
PEENDEM_KERNEL(BM_hertz_mindlin_simd)
PEENDEM_KERNEL(BM_hertz_plain_scalar)
PEENDEM_KERNEL(BM_hertz_tsuji_plain_scalar)
PEENDEM_KERNEL(BM_hertz_mindlin_plain_scalar)
BENCHMARK_TEMPLATE(BM_hertz_tsuji_handwritten, double)->Arg(10000)->Arg(100000);
BENCHMARK_TEMPLATE(BM_hertz_tsuji_simd_hwgather, double)->Arg(10000)->Arg(100000);
BENCHMARK_TEMPLATE(BM_hertz_tsuji_simd_hwgather, float)->Arg(10000)->Arg(100000);
BENCHMARK_TEMPLATE(BM_hertz_mindlin_simd_hwgather, double)->Arg(10000)->Arg(100000);
BENCHMARK_TEMPLATE(BM_hertz_tsuji_simd_buffered, double)->Arg(10000)->Arg(100000);
BENCHMARK_TEMPLATE(BM_hertz_tsuji_simd_shuffled, double)->Arg(10000)->Arg(100000);
BENCHMARK_TEMPLATE(BM_hertz_tsuji_third_scalar, double)->Arg(10000)->Arg(100000);
BENCHMARK_TEMPLATE(BM_hertz_tsuji_third_simd, double)->Arg(10000)->Arg(100000);
BENCHMARK_TEMPLATE(BM_hertz_mindlin_third_scalar, double)->Arg(10000)->Arg(100000);
BENCHMARK_TEMPLATE(BM_hertz_mindlin_third_simd, double)->Arg(10000)->Arg(100000);

// ---------------------------------------------------------------------------------------------
// A resolved shot-target contact (integrate/binary_impact.hpp), as the shot-peening scene
// integrates each one: the paper's shot (0.58 mm steel) on a steel wall, CoR 0.4, friction 0.3,
// 64 steps per elastic contact duration, the state sampled at every step of the scene's dt
// (20 % of Rayleigh's). Impacts at 100 m/s, the angle of attack cycling over 30-90 degrees
// (one impact after another: the steps of one impact depend on each other, a latency chain).
// Counters: time_per_impact and time_per_step (steps of the contact and sampled copies).
void BM_resolved_wall_impact(benchmark::State& state) {
  const HertzMindlinExact law{};
  const auto steel = Material<double>::steel();
  const double radius = 0.29e-3, dt = 6.269116540417137e-08;  // scene.md: 20 % of Rayleigh
  ImpactSetup<double> setup;
  setup.shot = Body<double>::solid_sphere(radius, steel.density());
  setup.shot.position = {0, 0, radius};
  setup.pair = sphere_wall(steel, radius, setup.shot.mass, steel);
  setup.normal_restitution = setup.tangential_restitution = 0.4;
  setup.friction = 0.3;
  std::vector<Body<double>> samples;
  samples.reserve(64);
  const auto keep = [&](const Body<double>& b, const std::optional<Body<double>>&) {
    samples.push_back(b);
  };
  // The restitution map is built on first use, outside the timing.
  setup.shot.velocity = {0, 0, -100};
  simulate_impact(law, setup, ResolvedContact{64});
  double impacts = 0, steps = 0;
  const auto t0 = clock_type::now();
  for (auto _ : state) {
    const double angle = (30 + 60 * std::fmod(impacts * 0.618034, 1.0)) * std::numbers::pi / 180;
    setup.shot.velocity = {100 * std::cos(angle), 0, -100 * std::sin(angle)};
    samples.clear();
    const auto r = simulate_impact(law, setup, ResolvedContact{64}, 0.5 * dt, dt, keep);
    benchmark::DoNotOptimize(r.rebound_velocity.data());
    impacts += 1, steps += double(r.steps_in_contact + long(samples.size()));
  }
  const double seconds = std::chrono::duration<double>(clock_type::now() - t0).count();
  state.counters["time_per_impact"] = seconds / impacts;
  state.counters["time_per_step"] = seconds / steps;
  state.counters["steps_per_impact"] = steps / impacts;
}
BENCHMARK(BM_resolved_wall_impact)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
