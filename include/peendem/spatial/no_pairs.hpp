// peendem/spatial/no_pairs.hpp: the pair policy for scenes without particle-particle contacts
// (e.g. sparse shot streams where only shot-target impacts matter). Stores nothing, finds nothing.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "peendem/spatial/pairs.hpp"

namespace peendem {

struct NoPairs {
  static constexpr bool needs_pairs = false;

  template <class Store>
  constexpr bool update(const Store&) const noexcept {
    return false;
  }
  constexpr void invalidate() const noexcept {}
  [[nodiscard]] constexpr PairView pairs() const noexcept { return {}; }
  [[nodiscard]] constexpr std::size_t rebuild_count() const noexcept { return 0; }
  [[nodiscard]] std::vector<std::uint32_t> previous_pair_index() const { return {}; }
};

}  // namespace peendem
