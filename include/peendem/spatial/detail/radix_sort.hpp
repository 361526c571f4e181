// peendem/spatial/detail/radix_sort.hpp: stable LSD radix sort of 64-bit keys on their low bits,
// optionally carrying a 32-bit payload. Buffers are caller-owned so repeated sorts (one per
// neighbour-list rebuild) do not allocate.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace peendem::detail {

/// Sorts keys[0, n) (and payload[0, n) alongside, if given) by the low `bits` bits of the key,
/// stably. Keys must be zero above `bits`. Spare buffers are grown to n; afterwards the sorted
/// data is in `keys`/`payload` (the vectors may have been swapped with the spares).
inline void radix_sort(std::vector<std::uint64_t>& keys, std::vector<std::uint64_t>& spare_keys,
                       std::vector<std::uint32_t>* payload,
                       std::vector<std::uint32_t>* spare_payload, std::size_t n, int bits,
                       std::vector<std::size_t>& histogram) {
  if (n < 2 || bits <= 0) return;
  if (n <= 64) {  // a few keys: insertion sort (stable), not histograms of 2^11 buckets
    for (std::size_t i = 1; i < n; ++i) {
      const std::uint64_t key = keys[i];
      const std::uint32_t carried = payload ? (*payload)[i] : 0;
      std::size_t j = i;
      for (; j > 0 && keys[j - 1] > key; --j) {
        keys[j] = keys[j - 1];
        if (payload) (*payload)[j] = (*payload)[j - 1];
      }
      keys[j] = key;
      if (payload) (*payload)[j] = carried;
    }
    return;
  }
  // Digits of at most 11 bits (a 16 KiB histogram stays in L1), balanced over the passes.
  const int passes = (bits + 10) / 11;
  const int digit_bits = (bits + passes - 1) / passes;
  const std::size_t buckets = std::size_t(1) << digit_bits;
  const std::uint64_t mask = buckets - 1;
  histogram.assign(std::size_t(passes) * buckets, 0);
  for (std::size_t i = 0; i < n; ++i)
    for (int d = 0; d < passes; ++d)
      ++histogram[d * buckets + ((keys[i] >> (d * digit_bits)) & mask)];
  if (spare_keys.size() < n) spare_keys.resize(n);
  if (payload && spare_payload->size() < n) spare_payload->resize(n);
  for (int d = 0; d < passes; ++d) {
    std::size_t* count = histogram.data() + d * buckets;
    if (std::find(count, count + buckets, n) != count + buckets) continue;  // all in one bucket
    std::size_t sum = 0;
    for (std::size_t b = 0; b < buckets; ++b) sum += std::exchange(count[b], sum);
    const int shift = d * digit_bits;
    const std::uint64_t* from = keys.data();
    std::uint64_t* to = spare_keys.data();
    if (payload) {
      const std::uint32_t* from_payload = payload->data();
      std::uint32_t* to_payload = spare_payload->data();
      for (std::size_t i = 0; i < n; ++i) {
        const std::size_t at = count[(from[i] >> shift) & mask]++;
        to[at] = from[i];
        to_payload[at] = from_payload[i];
      }
      payload->swap(*spare_payload);
    } else {
      for (std::size_t i = 0; i < n; ++i) to[count[(from[i] >> shift) & mask]++] = from[i];
    }
    keys.swap(spare_keys);
  }
}

}  // namespace peendem::detail
