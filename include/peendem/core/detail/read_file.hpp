// peendem/core/detail/read_file.hpp: a whole file read into a string, every failure (missing,
// unreadable, a directory, a read error) as one message that names the file.
#pragma once

#include <filesystem>
#include <fstream>
#include <ios>
#include <iterator>
#include <optional>
#include <string>
#include <system_error>

namespace peendem::detail {

/// The bytes of the file at `path`, or the reason they cannot be had ("cannot open the file
/// for reading", "is a directory", "reading the file failed: ..."), which the caller throws as
/// its own error type. libstdc++ throws std::ios_base::failure from a read of a directory even
/// with the stream's exceptions off; that becomes a reason too.
inline std::optional<std::string> read_whole_file(const std::string& path, std::string& reason) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    reason = "is a directory, not a file";
    return std::nullopt;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    reason = "cannot open the file for reading";
    return std::nullopt;
  }
  try {
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) {
      reason = "reading the file failed";
      return std::nullopt;
    }
    return bytes;
  } catch (const std::ios_base::failure& e) {
    reason = std::string("reading the file failed: ") + e.what();
    return std::nullopt;
  }
}

}  // namespace peendem::detail
