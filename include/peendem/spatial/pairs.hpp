// peendem/spatial/pairs.hpp: what every pair source hands to the contact stage: a read-only view
// of candidate pairs (i < j, particle indices), stable pair keys made of particle ids so
// per-contact history survives a rebuild, and the `PairSource` concept. No physical units here.
#pragma once

#include <algorithm>
#include <compare>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numeric>
#include <span>
#include <vector>

namespace peendem {

/// Candidate pairs as two parallel index arrays, sorted by `first`, then `second`, first < second.
/// A view: it stays valid until the source that made it rebuilds or is destroyed.
class PairView {
public:
  constexpr PairView() noexcept = default;
  constexpr PairView(const std::uint32_t* first, const std::uint32_t* second,
                     std::size_t size) noexcept
      : first_(first), second_(second), size_(size) {}

  [[nodiscard]] constexpr std::size_t size() const noexcept { return size_; }
  [[nodiscard]] constexpr bool empty() const noexcept { return size_ == 0; }
  [[nodiscard]] constexpr std::uint32_t first(std::size_t k) const noexcept { return first_[k]; }
  [[nodiscard]] constexpr std::uint32_t second(std::size_t k) const noexcept { return second_[k]; }
  [[nodiscard]] constexpr const std::uint32_t* first_data() const noexcept { return first_; }
  [[nodiscard]] constexpr const std::uint32_t* second_data() const noexcept { return second_; }

private:
  const std::uint32_t* first_ = nullptr;
  const std::uint32_t* second_ = nullptr;
  std::size_t size_ = 0;
};

/// A pair named by the stable ids of its particles, smaller id first, so it does not change
/// when swap-removal renumbers particle indices.
struct PairKey {
  std::uint64_t lo = 0;
  std::uint64_t hi = 0;
  friend constexpr auto operator<=>(const PairKey&, const PairKey&) = default;
};

[[nodiscard]] constexpr PairKey make_pair_key(std::uint64_t id_a, std::uint64_t id_b) noexcept {
  return id_a < id_b ? PairKey{id_a, id_b} : PairKey{id_b, id_a};
}

/// For std::unordered_map<PairKey, ...>: both ids go through the splitmix64 finalizer.
struct PairKeyHash {
  [[nodiscard]] std::size_t operator()(const PairKey& key) const noexcept {
    auto mix = [](std::uint64_t z) {
      z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
      z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
      return z ^ (z >> 31);
    };
    return static_cast<std::size_t>(mix(key.lo ^ mix(key.hi + 0x9e3779b97f4a7c15ULL)));
  }
};

/// Marks a current pair that had no counterpart in the previous list.
inline constexpr std::uint32_t no_previous_pair = std::numeric_limits<std::uint32_t>::max();

/// For each key in `current`, the index of the equal key in `previous`, or `no_previous_pair`.
/// Keys within one list are unique. O((P_prev + P_cur) log P_prev), deterministic.
[[nodiscard]] inline std::vector<std::uint32_t> match_pairs(std::span<const PairKey> previous,
                                                            std::span<const PairKey> current) {
  std::vector<std::uint32_t> by_key(previous.size());
  std::iota(by_key.begin(), by_key.end(), std::uint32_t(0));
  std::sort(by_key.begin(), by_key.end(),
            [&](std::uint32_t a, std::uint32_t b) { return previous[a] < previous[b]; });
  std::vector<std::uint32_t> previous_index(current.size(), no_previous_pair);
  for (std::size_t k = 0; k < current.size(); ++k) {
    const auto it = std::lower_bound(
        by_key.begin(), by_key.end(), current[k],
        [&](std::uint32_t a, const PairKey& key) { return previous[a] < key; });
    if (it != by_key.end() && previous[*it] == current[k]) previous_index[k] = *it;
  }
  return previous_index;
}

/// A neighbour-pair policy over particle storage `Store`: `update` refreshes the list when
/// needed and says whether it rebuilt; `pairs()` is the current list; after a rebuild,
/// `previous_pair_index()[k]` is where pair k sat in the list before (or `no_previous_pair`);
/// `needs_pairs` lets kernels drop the pair loop at compile time.
template <class P, class Store>
concept PairSource = requires(P source, const P& const_source, const Store& store, std::size_t k) {
  { P::needs_pairs } -> std::convertible_to<bool>;
  requires(P::needs_pairs || !P::needs_pairs);  // a constant expression
  { source.update(store) } -> std::same_as<bool>;
  source.invalidate();
  { const_source.pairs().size() } -> std::convertible_to<std::size_t>;
  { const_source.pairs().first(k) } -> std::convertible_to<std::uint32_t>;
  { const_source.pairs().second(k) } -> std::convertible_to<std::uint32_t>;
  { const_source.rebuild_count() } -> std::convertible_to<std::size_t>;
  { const_source.previous_pair_index() } -> std::convertible_to<std::vector<std::uint32_t>>;
};

}  // namespace peendem
