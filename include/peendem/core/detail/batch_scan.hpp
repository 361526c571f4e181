// peendem/core/detail/batch_scan.hpp: a scan over a run of candidates in xsimd batches, for the
// pair searches that test one particle against many (spatial/cell_list.hpp's sweep, the
// multi-rate close-pair search in scene/simulation.hpp), and a batch mask's lanes as bits.
#pragma once

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <xsimd/xsimd.hpp>

namespace peendem::detail {

/// The lanes of a batch's mask as bits, lane k at bit k: the mask register itself where it is
/// one (AVX-512: 8 to 64 bits), else from the lanes stored as bools (a vector register).
template <class Mask>
inline std::uint64_t lane_bits(const Mask& near) noexcept {
  if constexpr (sizeof(near.data) <= sizeof(std::uint64_t)) {  // a mask register's bits
    return std::uint64_t(near.data);
  } else {
    alignas(64) bool flag[Mask::size];
    near.store_aligned(flag);
    std::uint64_t bits = 0;
    for (std::size_t k = 0; k < Mask::size; ++k) bits |= std::uint64_t(flag[k]) << k;
    return bits;
  }
}

/// keep(q + k, true) for each near lane k among the first `lanes` of a batch's mask, k
/// ascending: one call per near lane, none for a batch with none (most are).
template <class Index, class Mask, class Keep>
inline void keep_lanes(Index q, const Mask& near, std::size_t lanes, const Keep& keep) {
  std::uint64_t bits = lane_bits(near);
  if (lanes < 64) bits &= (std::uint64_t(1) << lanes) - 1;
  for (; bits != 0; bits &= bits - 1) keep(q + Index(std::countr_zero(bits)), true);
}

/// Calls keep(q, near) for the candidates q in [begin, end), in order. near is
/// `test.template operator()<S>(q)`: over whole batches with S = xsimd::batch<T> (then one
/// keep(q, true) per near lane only), for the tail with S = T (one keep per candidate, near or
/// not). keep is meant to write its candidate unconditionally and advance its count by `near`,
/// so the tail costs no branch per candidate.
template <class T, class Index, class Test, class Keep>
inline void scan_in_batches(Index begin, Index end, const Test& test, const Keep& keep) {
  using B = xsimd::batch<T>;
  Index q = begin;
  for (; q + Index(B::size) <= end; q += Index(B::size))
    keep_lanes(q, test.template operator()<B>(q), B::size, keep);
  for (; q < end; ++q) keep(q, test.template operator()<T>(q));
}

/// As scan_in_batches, for a test whose arrays can be read up to a whole batch past `end`
/// (padded): the last, partial batch is tested as a batch too, its lanes from `end` on masked
/// off, instead of one candidate at a time. keep(q, true) is called for the near q < end only,
/// ascending.
template <class T, class Index, class Test, class Keep>
inline void scan_in_padded_batches(Index begin, Index end, const Test& test, const Keep& keep) {
  using B = xsimd::batch<T>;
  for (Index q = begin; q < end; q += Index(B::size)) {
    const std::size_t left = std::size_t(end - q);
    keep_lanes(q, test.template operator()<B>(q), std::min(left, B::size), keep);
  }
}

/// out[q] = value.template operator()<S>(q) for every q in [0, n): over whole batches with
/// S = xsimd::batch<T>, stored unaligned, for the tail with S = T.
template <class T, class Value>
inline void fill_in_batches(T* out, std::size_t n, const Value& value) {
  using B = xsimd::batch<T>;
  std::size_t q = 0;
  for (; q + B::size <= n; q += B::size) value.template operator()<B>(q).store_unaligned(out + q);
  for (; q < n; ++q) out[q] = value.template operator()<T>(q);
}

}  // namespace peendem::detail
