// peendem/core/detail/batch_scan.hpp: a scan over a run of candidates in xsimd batches, for the
// pair searches that test one particle against many (spatial/cell_list.hpp's sweep, the
// multi-rate close-pair search in scene/simulation.hpp).
#pragma once

#include <cstddef>
#include <xsimd/xsimd.hpp>

namespace peendem::detail {

/// keep(q + k, near lane k) for the first `lanes` lanes of a batch's mask, unless none is near.
template <class T, class Index, class Mask, class Keep>
inline void keep_lanes(Index q, const Mask& near, std::size_t lanes, const Keep& keep) {
  using B = xsimd::batch<T>;
  if (!xsimd::any(near)) return;
  alignas(64) T flag[B::size];
  xsimd::select(near, B(T(1)), B(T(0))).store_aligned(flag);
  for (std::size_t k = 0; k < lanes; ++k) keep(q + Index(k), flag[k] != T(0));
}

/// Calls keep(q, near) for every q in [begin, end), in order. near is
/// `test.template operator()<S>(q)`: over whole batches with S = xsimd::batch<T> (then one keep
/// per lane), for the tail with S = T. A batch none of whose lanes is near is skipped without a
/// keep (most are); keep is meant to write its candidate unconditionally and advance its count
/// by `near`, so a batch with one near lane costs no branch per lane.
template <class T, class Index, class Test, class Keep>
inline void scan_in_batches(Index begin, Index end, const Test& test, const Keep& keep) {
  using B = xsimd::batch<T>;
  Index q = begin;
  for (; q + Index(B::size) <= end; q += Index(B::size))
    keep_lanes<T>(q, test.template operator()<B>(q), B::size, keep);
  for (; q < end; ++q) keep(q, test.template operator()<T>(q));
}

/// Lanes of a batch of T ahead of its first one: 0, 1, ..., size - 1.
template <class T>
inline xsimd::batch<T> lane_offsets() noexcept {
  using B = xsimd::batch<T>;
  alignas(64) T lane[B::size];
  for (std::size_t k = 0; k < B::size; ++k) lane[k] = T(k);
  return B::load_aligned(lane);
}

/// As scan_in_batches, for a test whose arrays can be read up to a whole batch past `end`
/// (padded): the last, partial batch is tested as a batch too, its lanes from `end` on masked
/// off, instead of one candidate at a time. keep(q, near) is called for q < end only, every q
/// of a batch with a near lane; a batch's lanes and the tail's scalars are the same formula
/// (equal to the last bit only where the compiler fuses both alike).
template <class T, class Index, class Test, class Keep>
inline void scan_in_padded_batches(Index begin, Index end, const Test& test, const Keep& keep) {
  using B = xsimd::batch<T>;
  for (Index q = begin; q < end; q += Index(B::size)) {
    auto near = test.template operator()<B>(q);
    const std::size_t left = std::size_t(end - q);
    if (left >= B::size) {
      keep_lanes<T>(q, near, B::size, keep);
      continue;
    }
    keep_lanes<T>(q, near & (lane_offsets<T>() < B(T(left))), left, keep);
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
