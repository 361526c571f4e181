// io/vtk.hpp: particle snapshots, the impact map and the .pvd series, read back with a small
// reader of this test's own (not the writer's code) and compared value by value.
#include <doctest/doctest.h>

#include <unistd.h>

#include <charconv>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "peendem/io/vtk.hpp"

using namespace peendem;

namespace {

/// What the reader finds in a .vtp: the piece's counts and every DataArray's tokens by Name
/// ("Points" for the unnamed array inside <Points>), with its type and component count.
struct VtpFile {
  std::map<std::string, std::string> piece;  // Piece attributes
  struct Array {
    std::string type;
    int components = 1;
    std::vector<std::string> tokens;
  };
  std::map<std::string, Array> arrays;
  bool closed = false;  // </VTKFile> seen
};

std::string attribute(const std::string& tag, const std::string& name) {
  const std::string key = " " + name + "=\"";
  const auto at = tag.find(key);
  if (at == std::string::npos) return {};
  const auto start = at + key.size();
  return tag.substr(start, tag.find('"', start) - start);
}

VtpFile read_vtp(const std::string& text) {
  VtpFile file;
  const auto piece = text.find("<Piece ");
  REQUIRE(piece != std::string::npos);
  const std::string piece_tag = text.substr(piece, text.find('>', piece) - piece);
  for (const char* a : {"NumberOfPoints", "NumberOfVerts", "NumberOfPolys"})
    file.piece[a] = attribute(piece_tag, a);
  std::size_t at = 0;
  while ((at = text.find("<DataArray", at)) != std::string::npos) {
    const auto end_tag = text.find('>', at);
    const std::string tag = text.substr(at, end_tag - at);
    const auto close = text.find("</DataArray>", end_tag);
    REQUIRE(close != std::string::npos);
    std::string name = attribute(tag, "Name");
    if (name.empty()) {
      const auto points = text.rfind("<Points>", at);
      REQUIRE(points != std::string::npos);
      name = "Points";
    }
    VtpFile::Array array;
    array.type = attribute(tag, "type");
    const std::string components = attribute(tag, "NumberOfComponents");
    array.components = components.empty() ? 1 : std::stoi(components);
    std::istringstream body(text.substr(end_tag + 1, close - end_tag - 1));
    for (std::string token; body >> token;) array.tokens.push_back(token);
    file.arrays[name] = std::move(array);
    at = close;
  }
  file.closed = text.find("</VTKFile>") != std::string::npos;
  return file;
}

template <class V>
V number(const std::string& token) {
  V value{};
  const auto r = std::from_chars(token.data(), token.data() + token.size(), value);
  REQUIRE(r.ec == std::errc());
  REQUIRE(r.ptr == token.data() + token.size());
  return value;
}

std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

template <class T>
ParticleStore<T> some_particles(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ParticleStore<T> store;
  for (std::size_t i = 0; i < n; ++i) {
    ParticleInit<T> p;
    p.position = {T(1e-2 * u(rng)), T(1e-2 * u(rng)), T(1e-2 * u(rng))};
    p.velocity = {T(80 * u(rng)), T(80 * u(rng)), T(-80)};
    p.radius = T(0.58e-3 * (1 + 0.1 * u(rng)));
    p.mass = T(6e-6);
    store.add(p);
  }
  return store;
}

}  // namespace

TEST_CASE_TEMPLATE("particle snapshot reads back: counts, positions, velocity, radius, id", T,
                   double, float) {
  ParticleStore<T> store = some_particles<T>(7, 5);
  store.remove_at(2);  // ids no longer 0..n-1, the last particle moved into index 2
  std::ostringstream out;
  write_vtk_particles(out, store);
  const VtpFile file = read_vtp(out.str());
  CHECK(file.closed);
  const std::size_t n = store.size();
  REQUIRE(n == 6);
  CHECK(file.piece.at("NumberOfPoints") == "6");
  CHECK(file.piece.at("NumberOfVerts") == "6");
  const auto& points = file.arrays.at("Points");
  const auto& velocity = file.arrays.at("velocity");
  const auto& radius = file.arrays.at("radius");
  const auto& id = file.arrays.at("id");
  CHECK(points.components == 3);
  CHECK(velocity.components == 3);
  CHECK(radius.type == (std::is_same_v<T, float> ? "Float32" : "Float64"));
  CHECK(id.type == "UInt64");
  REQUIRE(points.tokens.size() == 3 * n);
  REQUIRE(velocity.tokens.size() == 3 * n);
  REQUIRE(radius.tokens.size() == n);
  REQUIRE(id.tokens.size() == n);
  for (std::size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) {  // shortest round-trip text: exact
      CHECK(number<T>(points.tokens[3 * i + std::size_t(c)]) == store.position[i][c]);
      CHECK(number<T>(velocity.tokens[3 * i + std::size_t(c)]) == store.velocity[i][c]);
    }
    CHECK(number<T>(radius.tokens[i]) == store.radius(i));
    CHECK(number<std::uint64_t>(id.tokens[i]) == store.id(i));
    CHECK(number<std::int64_t>(file.arrays.at("connectivity").tokens[i]) == std::int64_t(i));
    CHECK(number<std::int64_t>(file.arrays.at("offsets").tokens[i]) == std::int64_t(i + 1));
  }
  CHECK(number<std::uint64_t>(id.tokens[2]) == 6);  // the moved particle keeps its id

  std::ostringstream empty;
  write_vtk_particles(empty, ParticleStore<T>{});
  const VtpFile none = read_vtp(empty.str());
  CHECK(none.piece.at("NumberOfPoints") == "0");
  CHECK(none.arrays.at("radius").tokens.empty());
}

TEST_CASE("impact map reads back: peak force, spot count, CoR per impact point") {
  std::vector<TargetImpact<double>> impacts(3);
  for (std::size_t i = 0; i < impacts.size(); ++i) {
    impacts[i].time = 1e-4 * double(i + 1);
    impacts[i].point = {1e-3 * double(i), -2e-3, 0.0};
    impacts[i].peak_normal_force = 250.0 + 17.25 * double(i);
    impacts[i].spot_count = std::uint32_t(3 * i);
    impacts[i].normal_restitution = 0.4 + 0.05 * double(i);
    impacts[i].impact_speed = 80.0 - double(i) / 3.0;
  }
  std::ostringstream out;
  write_vtk_impact_map(out, impacts);
  const VtpFile file = read_vtp(out.str());
  CHECK(file.piece.at("NumberOfPoints") == "3");
  const auto& points = file.arrays.at("Points");
  REQUIRE(points.tokens.size() == 9);
  for (std::size_t i = 0; i < impacts.size(); ++i) {
    for (int c = 0; c < 3; ++c)
      CHECK(number<double>(points.tokens[3 * i + std::size_t(c)]) == impacts[i].point[c]);
    CHECK(number<double>(file.arrays.at("peak_normal_force").tokens[i]) ==
          impacts[i].peak_normal_force);
    CHECK(number<std::uint32_t>(file.arrays.at("spot_count").tokens[i]) == impacts[i].spot_count);
    CHECK(number<double>(file.arrays.at("normal_restitution").tokens[i]) ==
          impacts[i].normal_restitution);
    CHECK(number<double>(file.arrays.at("impact_speed").tokens[i]) == impacts[i].impact_speed);
    CHECK(number<double>(file.arrays.at("time").tokens[i]) == impacts[i].time);
  }
  CHECK(file.arrays.at("spot_count").type == "UInt32");
}

TEST_CASE("particle series: a snapshot every N steps, indexed by the .pvd") {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("peendem_test_vtk_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  VtkParticleSeries<double> series(dir, 10);
  ParticleStore<double> store = some_particles<double>(3, 9);
  std::size_t written = 0;
  for (std::uint64_t step = 0; step <= 35; ++step) {
    if (step == 15) store.add({{0, 0, 0.01}, {0, 0, -50}, {0, 0, 0}, 0.5e-3, 5e-6, 0});
    written += series.maybe_write(step, 1e-6 * double(step), store);
  }
  CHECK(written == 4);  // steps 0, 10, 20, 30
  REQUIRE(series.snapshots().size() == 4);
  const std::string pvd = slurp(series.collection_path());
  CHECK(series.collection_path().filename() == "particles.pvd");
  const char* names[] = {"particles_000000000.vtp", "particles_000000010.vtp",
                         "particles_000000020.vtp", "particles_000000030.vtp"};
  const std::size_t counts[] = {3, 3, 4, 4};
  std::size_t at = 0;
  for (int k = 0; k < 4; ++k) {
    at = pvd.find("<DataSet ", at);
    REQUIRE(at != std::string::npos);
    const std::string tag = pvd.substr(at, pvd.find("/>", at) - at);
    CHECK(attribute(tag, "file") == names[k]);
    CHECK(number<double>(attribute(tag, "timestep")) == 1e-6 * double(10 * k));
    const VtpFile file = read_vtp(slurp(dir / names[k]));
    CHECK(file.piece.at("NumberOfPoints") == std::to_string(counts[k]));
    ++at;
  }
  CHECK(pvd.find("<DataSet ", at) == std::string::npos);
  std::filesystem::remove_all(dir);

  CHECK_THROWS_AS(VtkParticleSeries<double>(dir, 0), peendem::invalid_argument);
  CHECK_THROWS_AS(VtkParticleSeries<double>(dir, 1, "a/b"), peendem::invalid_argument);
  std::filesystem::remove_all(dir);
}
