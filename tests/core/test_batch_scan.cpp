// The batch scans of core/detail/batch_scan.hpp against a plain loop: every candidate that
// passes is kept, in ascending order, none outside [begin, end), for every start and length
// around a batch's width; the padded scan's last batch reads past `end` but keeps nothing there.
#include <doctest/doctest.h>

#include <cstddef>
#include <random>
#include <type_traits>
#include <vector>
#include <xsimd/xsimd.hpp>

#include "peendem/core/detail/batch_scan.hpp"
#include "peendem/core/lanes.hpp"

namespace {

using peendem::load_lanes;
constexpr std::size_t lanes = xsimd::batch<double>::size;

/// What a scan kept: the candidates it passed as near, and every candidate it was called for.
struct Kept {
  std::vector<std::size_t> near, called;
};

template <bool padded>
Kept scan(const std::vector<double>& value, std::size_t begin, std::size_t end, double below) {
  Kept k;
  const double* v = value.data();
  const auto test = [&]<class S>(std::size_t q) { return load_lanes<S>(v, q) < S(below); };
  const auto keep = [&](std::size_t q, bool near) {
    k.called.push_back(q);
    if (near) k.near.push_back(q);
  };
  if constexpr (padded) peendem::detail::scan_in_padded_batches<double>(begin, end, test, keep);
  else peendem::detail::scan_in_batches<double>(begin, end, test, keep);
  return k;
}

/// 0, 1, ..., lanes - 1 as a batch.
xsimd::batch<double> lane_offsets() {
  alignas(64) double lane[lanes];
  for (std::size_t k = 0; k < lanes; ++k) lane[k] = double(k);
  return xsimd::batch<double>::load_aligned(lane);
}

std::vector<std::size_t> plain(const std::vector<double>& value, std::size_t begin,
                               std::size_t end, double below) {
  std::vector<std::size_t> near;
  for (std::size_t q = begin; q < end; ++q)
    if (value[q] < below) near.push_back(q);
  return near;
}

}  // namespace

TEST_CASE("batch scans keep exactly the near candidates of [begin, end), ascending") {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const std::size_t size = 5 * lanes + 3;
  // Values below 0.1 pass; the room past `size` holds passing values, which a scan that kept a
  // candidate from the padding would report.
  std::vector<double> value(size + lanes, 0.0);
  for (std::size_t q = 0; q < size; ++q) value[q] = unit(rng);
  for (const double below : {0.1, 2.0}) {  // few pass, all pass
    for (std::size_t begin = 0; begin <= 2 * lanes; ++begin)
      for (std::size_t end = begin; end <= size; ++end) {
        const auto expected = plain(value, begin, end, below);
        const Kept unpadded = scan<false>(value, begin, end, below);
        const Kept padded = scan<true>(value, begin, end, below);
        REQUIRE(unpadded.near == expected);
        REQUIRE(padded.near == expected);
        // A batch offers its near lanes only; the unpadded scan's scalar tail offers each.
        REQUIRE(padded.called == expected);
        const std::size_t tail = begin + (end - begin) / lanes * lanes;
        for (const std::size_t q : unpadded.called)
          if (q < tail) REQUIRE(value[q] < below);
        for (const Kept* k : {&unpadded, &padded})
          for (std::size_t i = 0; i < k->called.size(); ++i) {
            REQUIRE(k->called[i] >= begin);
            REQUIRE(k->called[i] < end);
            if (i > 0) REQUIRE(k->called[i] > k->called[i - 1]);
          }
      }
  }
}

TEST_CASE("padded scan: a whole batch per call, the last one masked") {
  // Near only from `end` on, within the batch that holds `end`: no keep at all (the lanes
  // past `end` are masked off before the batch is asked whether any lane is near).
  for (std::size_t end = 1; end <= 2 * lanes; ++end) {
    std::vector<double> value(4 * lanes, 1.0);
    for (std::size_t q = end; q < end + lanes; ++q) value[q] = 0.0;
    const Kept k = scan<true>(value, 0, end, 0.5);
    CHECK(k.called.empty());
    CHECK(k.near.empty());
  }
  std::vector<double> value;
  // One near candidate in the last, partial batch: kept, and no lane past `end` is offered.
  value.assign(3 * lanes, 1.0);
  value[lanes + 1] = 0.0;
  value[lanes + 2] = 0.0;  // past end below
  const Kept k = scan<true>(value, 0, lanes + 2, 0.5);
  CHECK(k.near == std::vector<std::size_t>{lanes + 1});
  CHECK(k.called.back() == lanes + 1);
}

TEST_CASE("fill_in_batches writes each of the n values once, nothing past them") {
  for (std::size_t n = 0; n <= 3 * lanes + 1; ++n) {
    std::vector<double> out(n + 1, -1.0);
    peendem::detail::fill_in_batches(out.data(), n, [&]<class S>(std::size_t q) {
      if constexpr (std::is_same_v<S, double>) return double(q);
      else return S(double(q)) + lane_offsets();  // q, q + 1, ...
    });
    for (std::size_t q = 0; q < n; ++q) REQUIRE(out[q] == double(q));
    CHECK(out[n] == -1.0);
  }
}
