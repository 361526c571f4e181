// peendem/core/detail/write_number.hpp: the shortest text that reads back to the same value
// (std::to_chars), for logs and files that are compared byte by byte.
#pragma once

#include <charconv>
#include <ostream>

namespace peendem::detail {

template <class V>
void write_number(std::ostream& out, V value) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.write(buffer, result.ptr - buffer);
}

}  // namespace peendem::detail
