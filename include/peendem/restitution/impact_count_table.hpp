// peendem/restitution/impact_count_table.hpp: CoR by the number of the impact at the spot.
// Dimensionless.
//
// Murugaratnam & Utili, Table 1 (after Bhuvanaraghavan et al. 2010, FE, 100 m/s, normal
// impact): e = 0.396, 0.540, 0.583, 0.763 for impact no. 1..4 on one spot. Later impacts keep
// the last value (the paper gives no more; a saturation the data only suggest). The table was
// computed at one speed and angle: applying it at others is the paper's simplification.
#pragma once

#include <algorithm>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "peendem/core/error.hpp"
#include "peendem/restitution/impact_info.hpp"

namespace peendem {

template <class T = double>
class ImpactCountTable {
public:
  static constexpr bool needs_spot_count = true;
  static constexpr bool needs_impact_conditions = false;

  /// The paper's table, normal and tangential alike.
  ImpactCountTable() : ImpactCountTable(paper_table()) {}

  /// Entry k is the CoR of impact no. k+1; the last entry holds for all later impacts. An
  /// empty tangential table means "same as normal". Throws peendem::invalid_argument on an
  /// empty normal table or a value outside (0, 1], naming e.g. "normal_table[2]".
  explicit ImpactCountTable(std::vector<T> normal_table, std::vector<T> tangential_table = {})
      : normal_(std::move(normal_table)), tangential_(std::move(tangential_table)) {
    if (normal_.empty())
      throw invalid_argument("normal_table", "normal_table is empty; it needs at least one value");
    if (tangential_.empty()) tangential_ = normal_;
    check("normal_table", normal_);
    check("tangential_table", tangential_);
  }

  static std::vector<T> paper_table() { return {T(0.396), T(0.540), T(0.583), T(0.763)}; }

  [[nodiscard]] T normal(const ImpactInfo<T>& impact) const noexcept {
    return normal_[std::min<std::size_t>(impact.spot_count, normal_.size() - 1)];
  }
  [[nodiscard]] T tangential(const ImpactInfo<T>& impact) const noexcept {
    return tangential_[std::min<std::size_t>(impact.spot_count, tangential_.size() - 1)];
  }
  [[nodiscard]] const std::vector<T>& normal_table() const noexcept { return normal_; }
  [[nodiscard]] const std::vector<T>& tangential_table() const noexcept { return tangential_; }

private:
  static void check(const char* name, const std::vector<T>& table) {
    for (std::size_t k = 0; k < table.size(); ++k)
      require_restitution(std::string(name) + "[" + std::to_string(k) + "]", table[k]);
  }

  std::vector<T> normal_, tangential_;
};

}  // namespace peendem
