// peendem/restitution/fixed.hpp: constant shot-target CoR (the paper's 0.4; shot-shot 0.5).
// Dimensionless.
#pragma once

#include "peendem/core/error.hpp"
#include "peendem/restitution/impact_info.hpp"

namespace peendem {

template <class T = double>
class FixedRestitution {
public:
  static constexpr bool needs_spot_count = false;
  static constexpr bool needs_impact_conditions = false;

  /// Both values in (0, 1]; throws peendem::invalid_argument naming "normal" or "tangential".
  FixedRestitution(T normal, T tangential) : normal_(normal), tangential_(tangential) {
    require_restitution("normal", normal);
    require_restitution("tangential", tangential);
  }
  /// The same value normal and tangential, as the paper's shot-shot e = 0.5.
  explicit FixedRestitution(T both) : FixedRestitution(both, both) {}

  [[nodiscard]] T normal(const ImpactInfo<T>&) const noexcept { return normal_; }
  [[nodiscard]] T tangential(const ImpactInfo<T>&) const noexcept { return tangential_; }

private:
  T normal_, tangential_;
};

}  // namespace peendem
