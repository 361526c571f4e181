// peendem/geometry/stl.hpp: read and write STL triangle meshes, ASCII and binary. An optional
// back-end: include it on purpose. SI units: coordinates are read as written, taken as metres
// (scale a millimetre file yourself).
//
// Reading: the format is detected from the content. A file whose size is 84 + 50 n, n the
// count at bytes 80..83, is binary, even if it begins with "solid" (many binary writers put
// "solid" in the header); otherwise a file beginning with "solid" is parsed as ASCII, and if
// that fails on a file holding control bytes (binary data), it is diagnosed as binary.
// Identical vertices are merged (TriangleMesh does it), so shared edges share indices.
// Stored facet normals are ignored: the vertex order defines the outward side.
// Policy: a degenerate (zero-area) facet is rejected, not skipped: it is an error in the file.
// Every malformed input throws peendem::invalid_argument, parameter "stl", with a message
// "<name>: line <L>: ..." (ASCII) or "<name>: byte <offset>: ..." (binary) saying what was
// expected: truncated data, triangle count mismatch, non-finite coordinates, a missing
// keyword ('vertex', 'endloop', 'endfacet', 'endsolid', ...), a degenerate facet, no facets.
#pragma once

#include <Eigen/Core>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "peendem/core/detail/read_file.hpp"
#include "peendem/core/error.hpp"
#include "peendem/geometry/detail/closest_point.hpp"
#include "peendem/geometry/mesh.hpp"

namespace peendem {
namespace detail {

[[noreturn]] inline void throw_stl(std::string_view name, std::string_view where,
                                   const std::string& what) {
  throw invalid_argument("stl", std::string(name) + ": " + std::string(where) + ": " + what);
}

inline bool stl_space(char c) noexcept {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

inline bool stl_keyword_is(std::string_view token, std::string_view keyword) noexcept {
  if (token.size() != keyword.size()) return false;
  for (std::size_t i = 0; i < token.size(); ++i) {
    const char c = token[i] >= 'A' && token[i] <= 'Z' ? char(token[i] - 'A' + 'a') : token[i];
    if (c != keyword[i]) return false;
  }
  return true;
}

inline bool stl_begins_with_solid(std::string_view bytes) noexcept {
  std::size_t i = 0;
  while (i < bytes.size() && stl_space(bytes[i])) ++i;
  return bytes.size() - i >= 5 && stl_keyword_is(bytes.substr(i, 5), "solid") &&
         (bytes.size() - i == 5 || stl_space(bytes[i + 5]));
}

/// No control bytes other than white space: binary STL almost always holds some (zero bytes
/// in the count and the attribute words).
inline bool stl_looks_like_text(std::string_view bytes) noexcept {
  for (const char c : bytes) {
    const auto u = static_cast<unsigned char>(c);
    if ((u < 0x20 && !stl_space(c)) || u == 0x7f) return false;
  }
  return true;
}

inline std::uint32_t read_u32_le(const char* p) noexcept {
  const auto b = [&](int i) { return std::uint32_t(static_cast<unsigned char>(p[i])); };
  return b(0) | (b(1) << 8) | (b(2) << 16) | (b(3) << 24);
}

inline void write_u32_le(std::ostream& out, std::uint32_t value) {
  const char bytes[4] = {char(value & 0xff), char((value >> 8) & 0xff), char((value >> 16) & 0xff),
                         char((value >> 24) & 0xff)};
  out.write(bytes, 4);
}

/// White-space separated tokens with the line each is on.
class StlTokenizer {
public:
  explicit StlTokenizer(std::string_view text) : text_(text) {}

  /// The next token, or empty at the end of the text.
  std::string_view next() {
    while (position_ < text_.size() && stl_space(text_[position_]))
      if (text_[position_++] == '\n') ++line_;
    if (position_ == text_.size()) return {};
    const std::size_t start = position_;
    while (position_ < text_.size() && !stl_space(text_[position_])) ++position_;
    token_line_ = line_;
    return text_.substr(start, position_ - start);
  }
  /// Skips the rest of the current line (a solid's name).
  void skip_line() {
    while (position_ < text_.size() && text_[position_] != '\n') ++position_;
  }
  /// Line of the last token returned (at the end of the text: of the last token in it).
  [[nodiscard]] std::size_t line() const noexcept { return token_line_; }

private:
  std::string_view text_;
  std::size_t position_ = 0, line_ = 1, token_line_ = 1;
};

inline std::string stl_describe(std::string_view token) {
  if (token.empty()) return "end of file";
  if (token.size() > 40) return "'" + std::string(token.substr(0, 40)) + "...'";
  return "'" + std::string(token) + "'";
}

template <class T>
TriangleMesh<T> build_stl_mesh(std::vector<Eigen::Matrix<T, 3, 1>> corners) {
  std::vector<typename TriangleMesh<T>::Triangle> triangles(corners.size() / 3);
  for (std::uint32_t t = 0; t < triangles.size(); ++t) triangles[t] = {3 * t, 3 * t + 1, 3 * t + 2};
  return TriangleMesh<T>(std::move(corners), std::move(triangles));
}

template <class T>
TriangleMesh<T> parse_ascii_stl(std::string_view text, std::string_view name) {
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  StlTokenizer tokens(text);
  const auto fail = [&](const std::string& what) {
    throw_stl(name, "line " + std::to_string(tokens.line()), what);
  };
  const auto expect = [&](std::string_view keyword) {
    const std::string_view token = tokens.next();
    if (!stl_keyword_is(token, keyword))
      fail("expected '" + std::string(keyword) + "', found " + stl_describe(token));
  };
  const auto number = [&](bool coordinate) -> T {
    const std::string_view token = tokens.next();
    std::string_view digits = token;
    if (!digits.empty() && digits.front() == '+') digits.remove_prefix(1);  // from_chars rejects '+'
    double value = 0;
    const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
    if (token.empty() || error == std::errc::invalid_argument || end != digits.data() + digits.size())
      fail("expected a number, found " + stl_describe(token));
    if (coordinate && (error == std::errc::result_out_of_range || !std::isfinite(T(value))))
      fail("vertex coordinate " + stl_describe(token) + " is not a finite number");
    return T(value);
  };

  std::vector<Vector3> corners;
  if (!stl_keyword_is(tokens.next(), "solid")) fail("expected 'solid'");
  tokens.skip_line();
  for (;;) {
    std::string_view token = tokens.next();
    if (stl_keyword_is(token, "endsolid")) {
      tokens.skip_line();
      token = tokens.next();
      if (token.empty()) break;
      if (stl_keyword_is(token, "solid")) {  // several solids in one file
        tokens.skip_line();
        continue;
      }
      fail("expected end of file or 'solid' after 'endsolid', found " + stl_describe(token));
    }
    if (!stl_keyword_is(token, "facet"))
      fail("expected 'facet' or 'endsolid', found " + stl_describe(token));
    const std::size_t facet_line = tokens.line();
    expect("normal");
    for (int i = 0; i < 3; ++i) number(false);  // ignored; the vertex order is the normal
    expect("outer");
    expect("loop");
    Vector3 corner[3];
    for (auto& c : corner) {
      expect("vertex");
      for (int i = 0; i < 3; ++i) c[i] = number(true);
    }
    expect("endloop");
    expect("endfacet");
    if (triangle_is_degenerate(corner[0], corner[1], corner[2]))
      throw_stl(name, "line " + std::to_string(facet_line),
                "facet " + std::to_string(corners.size() / 3) +
                    " is degenerate (zero area); allowed are facets of non-zero area");
    corners.insert(corners.end(), corner, corner + 3);
  }
  if (corners.empty()) fail("the file holds no facets: the mesh would be empty");
  return build_stl_mesh<T>(std::move(corners));
}

template <class T>
TriangleMesh<T> parse_binary_stl(std::string_view bytes, std::string_view name, std::string_view hint) {
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  const std::string suffix = std::string(hint);
  const std::size_t size = bytes.size();
  if (size < 84)
    throw_stl(name, "byte " + std::to_string(size),
              "truncated binary STL: expected an 80-byte header and a 4-byte facet count "
              "(84 bytes), the file ends at byte " + std::to_string(size) + suffix);
  const std::uint32_t count = read_u32_le(bytes.data() + 80);
  const std::uint64_t expected_size = 84 + 50 * std::uint64_t(count);
  const std::size_t whole = (size - 84) / 50;
  if (size < expected_size && (size - 84) % 50 != 0)
    throw_stl(name, "byte " + std::to_string(84 + 50 * whole),
              "truncated binary STL: facet " + std::to_string(whole) + " of " +
                  std::to_string(count) + " needs 50 bytes from here, the file ends at byte " +
                  std::to_string(size) + suffix);
  if (size != expected_size)
    throw_stl(name, "byte 80",
              "triangle count mismatch: the header says " + std::to_string(count) +
                  " facets (a file of 84 + 50 * " + std::to_string(count) + " = " +
                  std::to_string(expected_size) + " bytes), the file has " +
                  std::to_string(size) + " bytes" + suffix);
  if (count == 0) throw_stl(name, "byte 80", "the header says 0 facets: the mesh would be empty");

  std::vector<Vector3> corners(3 * std::size_t(count));
  for (std::size_t t = 0; t < count; ++t) {
    const std::size_t facet = 84 + 50 * t;  // normal (12 bytes, ignored), 3 vertices, 2 bytes
    for (std::size_t v = 0; v < 3; ++v)
      for (std::size_t i = 0; i < 3; ++i) {
        const std::size_t offset = facet + 12 + 12 * v + 4 * i;
        const float value = std::bit_cast<float>(read_u32_le(bytes.data() + offset));
        if (!std::isfinite(value))
          throw_stl(name, "byte " + std::to_string(offset),
                    "facet " + std::to_string(t) + ", vertex " + std::to_string(v) +
                        ": coordinate " + format_value(value) + " is not a finite number");
        corners[3 * t + v][i] = T(value);
      }
    if (triangle_is_degenerate(corners[3 * t], corners[3 * t + 1], corners[3 * t + 2]))
      throw_stl(name, "byte " + std::to_string(facet),
                "facet " + std::to_string(t) +
                    " is degenerate (zero area); allowed are facets of non-zero area");
  }
  return build_stl_mesh<T>(std::move(corners));
}

}  // namespace detail

/// Parses STL content held in memory; `name` (a file name) starts every error message.
template <class T = double>
TriangleMesh<T> read_stl_from_memory(std::string_view bytes, std::string_view name) {
  if (bytes.size() >= 84 && bytes.size() == 84 + 50 * std::uint64_t(detail::read_u32_le(bytes.data() + 80)))
    return detail::parse_binary_stl<T>(bytes, name, "");
  if (detail::stl_begins_with_solid(bytes)) {
    if (detail::stl_looks_like_text(bytes)) return detail::parse_ascii_stl<T>(bytes, name);
    return detail::parse_binary_stl<T>(
        bytes, name, " (the file begins with 'solid' but holds binary data: read as binary STL)");
  }
  return detail::parse_binary_stl<T>(
      bytes, name,
      detail::stl_looks_like_text(bytes) ? " (the file does not begin with 'solid': read as binary STL)" : "");
}

/// Reads an STL file (ASCII or binary, detected). Errors name the file.
template <class T = double>
TriangleMesh<T> read_stl(const std::string& path) {
  std::string reason;
  const std::optional<std::string> bytes = detail::read_whole_file(path, reason);
  if (!bytes) throw invalid_argument("stl", path + ": " + reason);
  return read_stl_from_memory<T>(*bytes, path);
}

/// ASCII STL, coordinates in the shortest form that reads back to the same T (std::to_chars).
template <class T>
void write_stl_ascii(std::ostream& out, const TriangleMesh<T>& mesh,
                     std::string_view solid_name = "peendem") {
  const auto put = [&](const Eigen::Matrix<T, 3, 1>& x) {
    for (int i = 0; i < 3; ++i) {
      char buffer[64];
      const auto end = std::to_chars(buffer, buffer + sizeof buffer, x[i]).ptr;
      out << ' ' << std::string_view(buffer, std::size_t(end - buffer));
    }
    out << '\n';
  };
  out << "solid " << solid_name << '\n';
  for (std::size_t t = 0; t < mesh.triangles().size(); ++t) {
    out << "  facet normal";
    put(mesh.normal(t));
    out << "    outer loop\n";
    for (const std::uint32_t v : mesh.triangles()[t]) {
      out << "      vertex";
      put(mesh.vertices()[v]);
    }
    out << "    endloop\n  endfacet\n";
  }
  out << "endsolid " << solid_name << '\n';
}

/// Binary STL (little-endian float32). `header`: up to 80 bytes, zero padded.
template <class T>
void write_stl_binary(std::ostream& out, const TriangleMesh<T>& mesh,
                      std::string_view header = "peendem binary STL") {
  char head[80] = {};
  header.copy(head, std::min<std::size_t>(header.size(), 80));
  out.write(head, 80);
  detail::write_u32_le(out, std::uint32_t(mesh.triangles().size()));
  const auto put = [&](const Eigen::Matrix<T, 3, 1>& x) {
    for (int i = 0; i < 3; ++i) detail::write_u32_le(out, std::bit_cast<std::uint32_t>(float(x[i])));
  };
  for (std::size_t t = 0; t < mesh.triangles().size(); ++t) {
    put(mesh.normal(t));
    for (const std::uint32_t v : mesh.triangles()[t]) put(mesh.vertices()[v]);
    out.write("\0\0", 2);  // attribute byte count
  }
}

namespace detail {
template <class Write>
void write_stl_file(const std::string& path, Write&& write) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw invalid_argument("path", path + ": cannot open the file for writing");
  write(out);
  out.flush();
  if (!out) throw invalid_argument("path", path + ": writing the file failed");
}
}  // namespace detail

template <class T>
void write_stl_ascii(const std::string& path, const TriangleMesh<T>& mesh,
                     std::string_view solid_name = "peendem") {
  detail::write_stl_file(path, [&](std::ostream& out) { write_stl_ascii(out, mesh, solid_name); });
}

template <class T>
void write_stl_binary(const std::string& path, const TriangleMesh<T>& mesh,
                      std::string_view header = "peendem binary STL") {
  detail::write_stl_file(path, [&](std::ostream& out) { write_stl_binary(out, mesh, header); });
}

}  // namespace peendem
