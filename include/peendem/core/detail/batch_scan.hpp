// peendem/core/detail/batch_scan.hpp: a scan over a run of candidates in xsimd batches, for the
// pair searches that test one particle against many (spatial/cell_list.hpp's sweep, the
// multi-rate close-pair search in scene/simulation.hpp).
#pragma once

#include <cstddef>
#include <xsimd/xsimd.hpp>

namespace peendem::detail {

/// Calls keep(q, near) for every q in [begin, end), in order. near is
/// `test.template operator()<S>(q)`: over whole batches with S = xsimd::batch<T> (then one keep
/// per lane), for the tail with S = T. A batch none of whose lanes is near is skipped without a
/// keep (most are); keep is meant to write its candidate unconditionally and advance its count
/// by `near`, so a batch with one near lane costs no branch per lane.
template <class T, class Index, class Test, class Keep>
inline void scan_in_batches(Index begin, Index end, const Test& test, const Keep& keep) {
  using B = xsimd::batch<T>;
  Index q = begin;
  for (; q + Index(B::size) <= end; q += Index(B::size)) {
    const auto near = test.template operator()<B>(q);
    if (!xsimd::any(near)) continue;
    alignas(64) T flag[B::size];
    xsimd::select(near, B(T(1)), B(T(0))).store_aligned(flag);
    for (std::size_t k = 0; k < B::size; ++k) keep(q + Index(k), flag[k] != T(0));
  }
  for (; q < end; ++q) keep(q, test.template operator()<T>(q));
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
