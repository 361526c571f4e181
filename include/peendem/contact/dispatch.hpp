// peendem/contact/dispatch.hpp: the pair-force loop (pair_loop.hpp) compiled for several x86
// architectures in one binary, the best one the CPU has picked at run time with xsimd 8.1's
// xsimd::dispatch. For users who ship binaries built for a baseline (e.g. -march=x86-64-v2).
// SI units, as pair_loop.hpp.
//
// How it is put together:
//  - dispatched_kernel<Law, T, Access> is declared here for every architecture; its body is
//    visible only in translation units that define PEENDEM_DISPATCH_ARCH (one per architecture,
//    compiled with that architecture's flags), where PEENDEM_DISPATCH_INSTANTIATE(Law, T, Access)
//    instantiates it. CMake's peendem_add_dispatched_kernels (cmake/peendemDispatch.cmake) makes
//    those translation units from a kernel source and defines PEENDEM_DISPATCH_ARCH_LIST (the
//    compiled architectures, best first) for the code that links them.
//  - add_pair_forces_dispatched<ArchList>(...) checks its inputs (the dispatcher calls noexcept)
//    and calls the kernel of the first architecture in ArchList the CPU supports.
//
// Kernel source (compiled once per architecture by peendem_add_dispatched_kernels):
//     #include <peendem/contact/dispatch.hpp>
//     PEENDEM_DISPATCH_INSTANTIATE(peendem::HertzMindlinTsuji, double, peendem::StoreAccess<double>)
// Caller (any flags):
//     peendem::add_pair_forces_dispatched<peendem::dispatched_archs>(law, c, store, pairs, h, dt);
//
// Limits: the list must end with an architecture every target CPU has (xsimd calls the last one
// unconditionally); xsimd 8.1 reads CPUID only (no check that the OS saves AVX-512 state).
// Inline functions that do not depend on the architecture (std::, small peendem helpers) are
// compiled in every kernel TU and merged by the linker, as with any multi-flag build; the loop's
// hot helpers are templates over the lane type or always inlined.
#pragma once

#include <xsimd/xsimd.hpp>

#include "peendem/contact/pair_loop.hpp"

namespace peendem {

/// Architecture names used by peendem_add_dispatched_kernels (ARCHS sse2 sse4.2 avx2 avx512).
using arch_sse2 = xsimd::sse2;
using arch_sse4_2 = xsimd::sse4_2;
using arch_avx2 = xsimd::fma3<xsimd::avx2>;  ///< -mavx2 -mfma
/// -mavx512f -mavx512cd -mavx512dq -mavx512bw -mavx512vl
using arch_avx512 = xsimd::avx512bw;

#ifdef PEENDEM_DISPATCH_ARCH_LIST
/// The architectures peendem_add_dispatched_kernels compiled, best first.
using dispatched_archs = xsimd::arch_list<PEENDEM_DISPATCH_ARCH_LIST>;
#endif

/// add_pair_forces<simd_lanes<Arch>> for one law, number type and particle access; defined only
/// where PEENDEM_DISPATCH_ARCH is (see the top of this header).
template <class Law, class T, class Access>
struct dispatched_kernel {
  template <class Arch>
  void operator()(Arch, const Law& law, const ContactCoefficients<T>& coefficients,
                  Access& particles, const PairList& pairs, pair_history_t<Law, T>& history,
                  T dt) const noexcept;
};

namespace detail {
template <class... Archs>
const char* first_supported_name(xsimd::arch_list<Archs...>) noexcept {
  const unsigned best = xsimd::available_architectures().best;
  const char* name = nullptr;
  // As xsimd::dispatch: the first with version <= best, else the last.
  ((name == nullptr && Archs::version() <= best ? (name = Archs::name(), 0) : 0), ...);
  const char* names[] = {Archs::name()...};
  return name ? name : names[sizeof...(Archs) - 1];
}
}  // namespace detail

/// Name of the architecture add_pair_forces_dispatched<ArchList> runs on this CPU (e.g. "avx2").
template <class ArchList>
const char* dispatched_arch_name() noexcept {
  return detail::first_supported_name(ArchList{});
}

/// add_pair_forces (pair_loop.hpp) on the best architecture of ArchList this CPU supports.
template <class ArchList, class Law, class T, class Access>
  requires ParticleAccess<Access>
void add_pair_forces_dispatched(const Law& law, const ContactCoefficients<T>& coefficients,
                                Access& particles, const PairList& pairs,
                                pair_history_t<Law, T>& history, T dt) {
  detail::check_history<T, Law>(history, pairs.size);  // before the noexcept dispatcher
  xsimd::dispatch<ArchList>(dispatched_kernel<Law, T, Access>{})(law, coefficients, particles,
                                                                 pairs, history, dt);
}

/// The same for laws without per-pair history.
template <class ArchList, class Law, class T, class Access>
  requires(ParticleAccess<Access> && !Law::needs_history)
void add_pair_forces_dispatched(const Law& law, const ContactCoefficients<T>& coefficients,
                                Access& particles, const PairList& pairs, T dt = T(0)) {
  pair_history_t<Law, T> none(pairs.size);
  add_pair_forces_dispatched<ArchList>(law, coefficients, particles, pairs, none, dt);
}

}  // namespace peendem

#ifdef PEENDEM_DISPATCH_ARCH
// The loop is inlined here: the same spurious GCC 12 warning as in pair_loop.hpp.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
template <class Law, class T, class Access>
template <class Arch>
void peendem::dispatched_kernel<Law, T, Access>::operator()(
    Arch, const Law& law, const ContactCoefficients<T>& coefficients, Access& particles,
    const PairList& pairs, pair_history_t<Law, T>& history, T dt) const noexcept {
  static_assert(std::is_same_v<Arch, PEENDEM_DISPATCH_ARCH>,
                "a kernel TU instantiates only its own architecture");
  add_pair_forces<simd_lanes<Arch>>(law, coefficients, particles, pairs, history, dt);
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

/// Instantiates the kernel of (Law, T, Access) for this TU's architecture. Law and Access must be
/// names without top-level commas (use the aliases, e.g. HertzMindlinTsuji).
#define PEENDEM_DISPATCH_INSTANTIATE(Law, T, Access)                                          \
  template void peendem::dispatched_kernel<Law, T, Access>::operator()<PEENDEM_DISPATCH_ARCH>( \
      PEENDEM_DISPATCH_ARCH, const Law&, const peendem::ContactCoefficients<T>&, Access&,      \
      const peendem::PairList&, peendem::pair_history_t<Law, T>&, T) const noexcept;
#endif
