// peendem/core/detail/read_file.hpp: a file opened for reading, or read whole into a string, with
// every failure (missing, unreadable, a directory, a read error) as a reason the caller reports.
#pragma once

#include <filesystem>
#include <fstream>
#include <ios>
#include <iterator>
#include <optional>
#include <string>
#include <system_error>
#include <utility>

namespace peendem::detail {

/// An input stream on the file at `path`, or the reason there is none ("is a directory, not a
/// file", "cannot open the file for reading"). A directory is refused before it is opened:
/// libstdc++ opens one as a file, and its first read then fails (std::ios_base::failure from a
/// stream iterator, a silent end of file from std::getline).
inline std::optional<std::ifstream> open_input_file(const std::filesystem::path& path,
                                                    std::string& reason) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    reason = "is a directory, not a file";
    return std::nullopt;
  }
  std::optional<std::ifstream> in(std::in_place, path, std::ios::binary);
  if (!*in) {
    reason = "cannot open the file for reading";
    return std::nullopt;
  }
  return in;
}

/// The bytes of the file at `path`, or the reason they cannot be had (open_input_file's, or
/// "reading the file failed: ..."), which the caller throws as its own error type.
inline std::optional<std::string> read_whole_file(const std::filesystem::path& path,
                                                  std::string& reason) {
  std::optional<std::ifstream> in = open_input_file(path, reason);
  if (!in) return std::nullopt;
  try {
    std::string bytes((std::istreambuf_iterator<char>(*in)), std::istreambuf_iterator<char>());
    if (in->bad()) {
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
