// peendem/core/error.hpp: the exceptions peendem throws, and the checks that build their messages.
#pragma once

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

namespace peendem {

/// Bad physical input: the message names the parameter, the value given and the allowed range.
class invalid_argument : public std::invalid_argument {
public:
  invalid_argument(std::string_view parameter, const std::string& message)
      : std::invalid_argument(message), parameter_(parameter) {}
  [[nodiscard]] const std::string& parameter() const noexcept { return parameter_; }

private:
  std::string parameter_;
};

/// A simulation that left the range where its results mean anything (NaN, runaway overlap,
/// energy growth, an unstable step): the message names the particle, step and quantity.
class simulation_error : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

namespace detail {

template <class T>
std::string format_value(T value) {
  std::ostringstream out;
  out.precision(9);
  out << value;
  return out.str();
}

[[noreturn]] inline void throw_out_of_range(std::string_view parameter, const std::string& value,
                                            std::string_view allowed) {
  throw invalid_argument(parameter, std::string(parameter) + " = " + value +
                                        " is outside the allowed range " + std::string(allowed));
}

}  // namespace detail

/// Interval ends for `require_in`: open `(`, closed `[`.
enum class bound { open, closed };

/// Throws `peendem::invalid_argument` unless lo <(=) value <(=) hi. NaN always fails.
template <class T>
void require_in(std::string_view parameter, T value, T lo, bound lo_kind, T hi, bound hi_kind) {
  const bool above = lo_kind == bound::open ? value > lo : value >= lo;
  const bool below = hi_kind == bound::open ? value < hi : value <= hi;
  if (above && below) return;
  std::ostringstream allowed;
  allowed.precision(9);
  allowed << (lo_kind == bound::open ? '(' : '[') << lo << ", " << hi
          << (hi_kind == bound::open ? ')' : ']');
  detail::throw_out_of_range(parameter, detail::format_value(value), allowed.str());
}

/// value > 0 and finite.
template <class T>
void require_positive(std::string_view parameter, T value) {
  if (std::isfinite(value) && value > T(0)) return;
  detail::throw_out_of_range(parameter, detail::format_value(value), "(0, inf), finite");
}

/// value >= 0 and finite.
template <class T>
void require_non_negative(std::string_view parameter, T value) {
  if (std::isfinite(value) && value >= T(0)) return;
  detail::throw_out_of_range(parameter, detail::format_value(value), "[0, inf), finite");
}

/// value finite (not NaN, not infinite).
template <class T>
void require_finite(std::string_view parameter, T value) {
  if (std::isfinite(value)) return;
  detail::throw_out_of_range(parameter, detail::format_value(value), "finite numbers");
}

/// Coefficient of restitution: (0, 1].
template <class T>
void require_restitution(std::string_view parameter, T value) {
  require_in(parameter, value, T(0), bound::open, T(1), bound::closed);
}

}  // namespace peendem
