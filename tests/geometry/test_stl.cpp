// STL reading and writing: ASCII and binary round trips, a binary header beginning with
// "solid", shipped files, and broken files each rejected with the line or byte offset.
#include <doctest/doctest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "peendem/geometry/stl.hpp"
#include "support/invalid_argument.hpp"

using peendem::TriangleMesh;

namespace {
using V = Eigen::Matrix<double, 3, 1>;
using Tri = std::array<std::uint32_t, 3>;

// A height field over an n x n grid with random heights: many shared edges and vertices.
TriangleMesh<double> random_height_field(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> height(-1e-3, 1e-3);
  std::vector<V> v;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) v.emplace_back(0.01 * i / n + 1e-9 * i * j, 0.01 * j / n, height(rng));
  std::vector<Tri> t;
  const auto at = [&](int i, int j) { return std::uint32_t(i * (n + 1) + j); };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      t.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      t.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  return {v, t};
}

// double -> float32 -> double. Through a volatile: GCC 12.2 at -O2 (SLP vectorizer) folds a
// pair of such round trips into the identity.
double to_float32(double x) {
  volatile float rounded = float(x);
  return double(rounded);
}

// Corner k of triangle t.
template <class T>
Eigen::Matrix<T, 3, 1> corner(const TriangleMesh<T>& mesh, std::size_t t, int k) {
  return mesh.vertices()[mesh.triangles()[t][k]];
}

// Same triangles, corner by corner, after the coordinates pass through `round`.
template <class Round>
void check_same_mesh(const TriangleMesh<double>& read, const TriangleMesh<double>& written, Round round) {
  REQUIRE(read.triangles().size() == written.triangles().size());
  CHECK(read.vertices().size() == written.vertices().size());  // merged again into shared vertices
  CHECK(read.edges().size() == written.edges().size());
  for (std::size_t t = 0; t < read.triangles().size(); ++t)
    for (int k = 0; k < 3; ++k) {
      const V original = corner(written, t, k);
      const V expected(round(original[0]), round(original[1]), round(original[2]));
      CHECK(corner(read, t, k) == expected);
    }
}

std::string ascii_of(const TriangleMesh<double>& mesh) {
  std::ostringstream out;
  peendem::write_stl_ascii(out, mesh, "test");
  return out.str();
}
std::string binary_of(const TriangleMesh<double>& mesh, std::string_view header = "peendem test") {
  std::ostringstream out;
  peendem::write_stl_binary(out, mesh, header);
  return out.str();
}

// The message of the invalid_argument thrown by reading `bytes`, checked to name "stl".
std::string error_of(const std::string& bytes, std::string_view name = "broken.stl") {
  try {
    (void)peendem::read_stl_from_memory(bytes, name);
  } catch (const peendem::invalid_argument& e) {
    CHECK(e.parameter() == "stl");
    return e.what();
  }
  return "(no exception)";
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

/// "parameter|message" of read_stl's rejection of the file at path; empty if it reads it.
std::string stl_rejection(const std::string& path) {
  return peendem_test::parameter_and_message_of([&] { (void)peendem::read_stl(path); });
}

void put_u32(std::string& bytes, std::size_t offset, std::uint32_t value) {
  for (int i = 0; i < 4; ++i) bytes[offset + i] = char((value >> (8 * i)) & 0xff);
}

// A two-facet ASCII file, one keyword or vertex a line (line numbers below are 1-based).
std::vector<std::string> square_lines() {
  return {"solid test",          "facet normal 0 0 1", "outer loop", "vertex 0 0 0", "vertex 1 0 0",
          "vertex 1 1 0",        "endloop",            "endfacet",   "facet normal 0 0 1",
          "outer loop",          "vertex 0 0 0",       "vertex 1 1 0", "vertex 0 1 0",
          "endloop",             "endfacet",           "endsolid test"};
}
std::string join(const std::vector<std::string>& lines) {
  std::string text;
  for (const auto& line : lines) text += line + "\n";
  return text;
}

std::string data_path(const std::string& file) { return std::string(PEENDEM_TEST_DATA_DIR) + "/geometry/" + file; }
}  // namespace

TEST_CASE("ASCII round trip is exact (shortest round-trip digits)") {
  const auto mesh = random_height_field(12, 1);
  check_same_mesh(peendem::read_stl_from_memory(ascii_of(mesh), "mem.stl"), mesh, [](double x) { return x; });
}

TEST_CASE("binary round trip equals the float32-rounded coordinates") {
  const auto mesh = random_height_field(12, 2);
  const std::string bytes = binary_of(mesh);
  CHECK(bytes.size() == 84 + 50 * mesh.triangles().size());
  check_same_mesh(peendem::read_stl_from_memory(bytes, "mem.stl"), mesh,
                  to_float32);
}

TEST_CASE("a binary file whose header begins with \"solid\" is read as binary") {
  const auto mesh = random_height_field(3, 3);
  const std::string bytes = binary_of(mesh, "solid this is not ascii");
  REQUIRE(bytes.rfind("solid this", 0) == 0);
  check_same_mesh(peendem::read_stl_from_memory(bytes, "mem.stl"), mesh,
                  to_float32);
  // ... and when truncated, it is diagnosed as binary, not as broken ASCII.
  const std::string message = error_of(bytes.substr(0, 84 + 50 + 20));
  CHECK(contains(message, "byte 134"));
  CHECK(contains(message, "truncated"));
}

TEST_CASE("files: write, read back; read as float; a missing file is named") {
  const auto mesh = random_height_field(4, 4);
  const auto dir = std::filesystem::temp_directory_path();
  const std::string unique = std::to_string(std::random_device{}());
  const std::string ascii = (dir / ("peendem_test_stl_" + unique + "_a.stl")).string();
  const std::string binary = (dir / ("peendem_test_stl_" + unique + "_b.stl")).string();
  peendem::write_stl_ascii(ascii, mesh);
  peendem::write_stl_binary(binary, mesh);
  check_same_mesh(peendem::read_stl(ascii), mesh, [](double x) { return x; });
  check_same_mesh(peendem::read_stl(binary), mesh, to_float32);
  const auto as_float = peendem::read_stl<float>(binary);
  CHECK(as_float.triangles().size() == mesh.triangles().size());
  CHECK(corner(as_float, 5, 1) == corner(mesh, 5, 1).cast<float>());
  std::filesystem::remove(ascii);
  std::filesystem::remove(binary);
  try {
    (void)peendem::read_stl(ascii);
    FAIL("no exception");
  } catch (const peendem::invalid_argument& e) {
    CHECK(contains(e.what(), ascii));
  }
}

TEST_CASE("the shipped tetrahedron (tabs, CRLF, upper case, '+', exponents) reads") {
  const auto mesh = peendem::read_stl(data_path("tetrahedron.stl"));
  CHECK(mesh.vertices().size() == 4);
  CHECK(mesh.triangles().size() == 4);
  CHECK(mesh.edges().size() == 6);
  const V centroid(0.25, 0.25, 0.25);
  for (std::size_t t = 0; t < 4; ++t) CHECK(mesh.normal(t).dot(corner(mesh, t, 0) - centroid) > 0);
  for (std::size_t e = 0; e < 6; ++e) CHECK(mesh.edge_triangles(e).size() == 2);
  // Line 20 (a vertex) and line 21 (endloop) removed from copies of it:
  const std::string missing_vertex = data_path("tetrahedron_missing_vertex.stl");
  const std::string missing_endloop = data_path("tetrahedron_missing_endloop.stl");
  for (const auto& [path, expected] : {std::pair{missing_vertex, std::string("line 20: expected 'vertex', found 'endloop'")},
                                       std::pair{missing_endloop, std::string("line 21: expected 'endloop', found 'endfacet'")}}) {
    CHECK(contains(stl_rejection(path), "stl|" + path + ": " + expected));
  }
}

TEST_CASE("a missing file and a directory are refused with the path and the reason") {
  const std::string missing = data_path("no_such_file.stl"), directory = data_path("");
  for (const auto& [path, reason] : {std::pair{missing, std::string("cannot open the file")},
                                     std::pair{directory, std::string("is a directory")}}) {
    CHECK(contains(stl_rejection(path), "stl|" + path + ": " + reason));
  }
}

TEST_CASE("broken ASCII files name the line and what was expected") {
  REQUIRE(peendem::read_stl_from_memory(join(square_lines()), "ok.stl").triangles().size() == 2);
  struct Case {
    const char* what;
    int line;                // 1-based line to replace (or delete: empty replacement)
    const char* replacement;  // nullptr: delete the line
    int expected_line;
    const char* expected_text;
  };
  const Case cases[] = {
      {"missing vertex", 13, nullptr, 13, "expected 'vertex', found 'endloop'"},
      {"missing endloop", 7, nullptr, 7, "expected 'endloop', found 'endfacet'"},
      {"missing endfacet", 8, nullptr, 8, "expected 'endfacet', found 'facet'"},
      {"missing endsolid", 16, nullptr, 15, "expected 'facet' or 'endsolid', found end of file"},
      {"missing outer loop", 10, nullptr, 10, "expected 'outer', found 'vertex'"},
      {"misspelt loop", 3, "outer lop", 3, "expected 'loop', found 'lop'"},
      {"nan coordinate", 5, "vertex 1 nan 0", 5, "vertex coordinate 'nan' is not a finite number"},
      {"inf coordinate", 12, "vertex 1 1 -inf", 12, "vertex coordinate '-inf' is not a finite number"},
      {"overflowing coordinate", 11, "vertex 1e999 0 0", 11, "vertex coordinate '1e999' is not a finite number"},
      {"not a number", 4, "vertex 0 zero 0", 4, "expected a number, found 'zero'"},
      {"too few numbers", 6, "vertex 1 1", 7, "expected a number, found 'endloop'"},
      {"degenerate facet", 6, "vertex 2 0 0", 2, "facet 0 is degenerate (zero area)"},
      {"junk after endsolid", 16, "endsolid test\nleftover", 17, "expected end of file or 'solid' after 'endsolid', found 'leftover'"},
      {"junk instead of facet", 9, "facets normal 0 0 1", 9, "expected 'facet' or 'endsolid', found 'facets'"},
  };
  for (const Case& c : cases) {
    CAPTURE(std::string(c.what));
    auto lines = square_lines();
    if (c.replacement) lines[c.line - 1] = c.replacement;
    else lines.erase(lines.begin() + (c.line - 1));
    const std::string message = error_of(join(lines));
    CAPTURE(message);
    CHECK(contains(message, "broken.stl: line " + std::to_string(c.expected_line) + ": " + c.expected_text));
  }
  CHECK(contains(error_of("solid empty\nendsolid empty\n"), "broken.stl: line 2: the file holds no facets"));
  CHECK(contains(error_of("solid"), "line 1: expected 'facet' or 'endsolid', found end of file"));
  // Text not beginning with "solid" is taken for binary and says so.
  CHECK(contains(error_of("facet normal 0 0 1\n" + std::string(100, ' ')), "does not begin with 'solid'"));
}

TEST_CASE("broken binary files name the byte offset and what was expected") {
  const TriangleMesh<double> square({V(0, 0, 0), V(1, 0, 0), V(1, 1, 0), V(0, 1, 0)}, {Tri{0, 1, 2}, Tri{0, 2, 3}});
  const std::string good = binary_of(square);
  REQUIRE(good.size() == 184);
  REQUIRE(peendem::read_stl_from_memory(good, "ok.stl").triangles().size() == 2);

  CHECK(contains(error_of(good.substr(0, 150)),
                 "broken.stl: byte 134: truncated binary STL: facet 1 of 2 needs 50 bytes from here, the file ends at byte 150"));
  CHECK(contains(error_of(good.substr(0, 50)), "broken.stl: byte 50: truncated binary STL"));
  std::string three = good;
  put_u32(three, 80, 3);
  CHECK(contains(error_of(three), "broken.stl: byte 80: triangle count mismatch: the header says 3 facets"));
  CHECK(contains(error_of(good + "extra!"), "byte 80: triangle count mismatch"));
  // Facet 1, vertex 2, y coordinate: 84 + 50 + 12 (normal) + 2 * 12 + 4 = 174.
  std::string with_nan = good;
  put_u32(with_nan, 174, std::bit_cast<std::uint32_t>(std::numeric_limits<float>::quiet_NaN()));
  CHECK(contains(error_of(with_nan), "broken.stl: byte 174: facet 1, vertex 2: coordinate nan is not a finite number"));
  std::string with_inf = good;
  put_u32(with_inf, 84 + 12, std::bit_cast<std::uint32_t>(std::numeric_limits<float>::infinity()));
  CHECK(contains(error_of(with_inf), "byte 96: facet 0, vertex 0: coordinate inf"));
  // Facet 1's third vertex onto its first: zero area.
  std::string degenerate = good;
  degenerate.replace(84 + 50 + 12 + 24, 12, degenerate.substr(84 + 50 + 12, 12));
  CHECK(contains(error_of(degenerate), "broken.stl: byte 134: facet 1 is degenerate (zero area)"));
  std::string empty = good.substr(0, 84);
  put_u32(empty, 80, 0);
  CHECK(contains(error_of(empty), "byte 80: the header says 0 facets"));
  CHECK(contains(error_of(""), "byte 0: truncated binary STL"));
}
