// peendem/io/vtk.hpp: VTK XML PolyData (.vtp, ASCII) for ParaView: particle snapshots
// (position, velocity, radius, id), a series of them indexed by a .pvd collection, and the
// target's impact map (impact points with peak force, spot count, CoR, speed). SI units
// (m, m/s, N, s).
//
// Format: "VTK File Formats", VTK User's Guide (Kitware), XML PolyData: one <Piece> with
// <Points>, one vertex cell per point (<Verts>) so ParaView draws them without a filter, and
// <PointData> arrays. Numbers in shortest round-trip text (std::to_chars): files read back to
// the same values on every platform and locale. In ParaView, Glyph (sphere, scale by "radius",
// scale factor 2) shows the shots at size.
#pragma once

#include <Eigen/Core>
#include <charconv>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "peendem/core/detail/write_number.hpp"
#include "peendem/core/error.hpp"
#include "peendem/core/particles.hpp"
#include "peendem/observe/events.hpp"

namespace peendem {

namespace detail {

template <class V>
constexpr const char* vtk_type_name() {
  if constexpr (std::is_same_v<V, float>) return "Float32";
  else if constexpr (std::is_same_v<V, double>) return "Float64";
  else if constexpr (std::is_same_v<V, std::uint64_t>) return "UInt64";
  else if constexpr (std::is_same_v<V, std::uint32_t>) return "UInt32";
  else if constexpr (std::is_same_v<V, std::int64_t>) return "Int64";
  else static_assert(sizeof(V) == 0, "unsupported VTK array type");
}

/// One <DataArray>: n tuples of `components` values from get(i, c).
template <class V, class Get>
void write_vtk_array(std::ostream& out, const char* name, int components, std::size_t n, Get&& get) {
  out << "        <DataArray type=\"" << vtk_type_name<V>() << '"';
  if (name) out << " Name=\"" << name << '"';
  if (components != 1) out << " NumberOfComponents=\"" << components << '"';
  out << " format=\"ascii\">\n";
  for (std::size_t i = 0; i < n; ++i) {
    out << "          ";
    for (int c = 0; c < components; ++c) {
      if (c) out << ' ';
      write_number(out, static_cast<V>(get(i, c)));
    }
    out << '\n';
  }
  out << "        </DataArray>\n";
}

/// The file around the point data: header, <PointData> (written by `point_data`), <Points>
/// from position(i, c), one vertex per point, footer.
template <class T, class Position, class PointData>
void write_vtk_polydata(std::ostream& out, std::size_t n, Position&& position,
                        PointData&& point_data) {
  out << "<?xml version=\"1.0\"?>\n"
         "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
         "header_type=\"UInt64\">\n  <PolyData>\n    <Piece NumberOfPoints=\""
      << n << "\" NumberOfVerts=\"" << n
      << "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n      <PointData>\n";
  point_data();
  out << "      </PointData>\n      <Points>\n";
  write_vtk_array<T>(out, nullptr, 3, n, position);
  out << "      </Points>\n      <Verts>\n";
  write_vtk_array<std::int64_t>(out, "connectivity", 1, n,
                                [](std::size_t i, int) { return std::int64_t(i); });
  write_vtk_array<std::int64_t>(out, "offsets", 1, n,
                                [](std::size_t i, int) { return std::int64_t(i + 1); });
  out << "      </Verts>\n    </Piece>\n  </PolyData>\n</VTKFile>\n";
}

}  // namespace detail

/// One particle snapshot: points at the centres; arrays "velocity" (m/s, 3 components),
/// "radius" (m), "id" (stable particle id).
template <class T>
void write_vtk_particles(std::ostream& out, const ParticleStore<T>& particles) {
  const std::size_t n = particles.size();
  detail::write_vtk_polydata<T>(
      out, n, [&](std::size_t i, int c) { return particles.position.component(c)[i]; },
      [&] {
        detail::write_vtk_array<T>(out, "velocity", 3, n, [&](std::size_t i, int c) {
          return particles.velocity.component(c)[i];
        });
        detail::write_vtk_array<T>(out, "radius", 1, n,
                                   [&](std::size_t i, int) { return particles.radius(i); });
        detail::write_vtk_array<std::uint64_t>(out, "id", 1, n,
                                               [&](std::size_t i, int) { return particles.id(i); });
      });
}

/// The target's impact map, one point per impact at its spot: arrays "peak_normal_force"
/// (N), "spot_count" (earlier impacts at the spot), "normal_restitution" (CoR),
/// "impact_speed" (m/s), "time" (s).
template <class T>
void write_vtk_impact_map(std::ostream& out, const std::vector<TargetImpact<T>>& impacts) {
  const std::size_t n = impacts.size();
  detail::write_vtk_polydata<T>(
      out, n, [&](std::size_t i, int c) { return impacts[i].point[c]; },
      [&] {
        detail::write_vtk_array<T>(out, "peak_normal_force", 1, n, [&](std::size_t i, int) {
          return impacts[i].peak_normal_force;
        });
        detail::write_vtk_array<std::uint32_t>(
            out, "spot_count", 1, n, [&](std::size_t i, int) { return impacts[i].spot_count; });
        detail::write_vtk_array<T>(out, "normal_restitution", 1, n, [&](std::size_t i, int) {
          return impacts[i].normal_restitution;
        });
        detail::write_vtk_array<T>(out, "impact_speed", 1, n,
                                   [&](std::size_t i, int) { return impacts[i].impact_speed; });
        detail::write_vtk_array<T>(out, "time", 1, n,
                                   [&](std::size_t i, int) { return impacts[i].time; });
      });
}

/// Particle snapshots every `every_steps` steps as DIR/STEM_<step>.vtp (step zero-padded to 9
/// digits), indexed by DIR/STEM.pvd (rewritten after each snapshot, so it is always complete;
/// ParaView opens it as a time series).
template <class T = double>
class VtkParticleSeries {
public:
  VtkParticleSeries(std::filesystem::path directory, std::uint64_t every_steps,
                    std::string stem = "particles")
      : directory_(std::move(directory)), every_steps_(every_steps), stem_(std::move(stem)) {
    require_positive("every_steps", double(every_steps));
    if (stem_.empty() || stem_.find('/') != std::string::npos)
      throw invalid_argument("stem", "stem = \"" + stem_ + "\" is outside the allowed range: a "
                                                          "non-empty file name without '/'");
    std::filesystem::create_directories(directory_);
  }

  /// Writes a snapshot when step is a multiple of every_steps; returns whether it did.
  bool maybe_write(std::uint64_t step, T time, const ParticleStore<T>& particles) {
    if (step % every_steps_ != 0) return false;
    write(step, time, particles);
    return true;
  }

  /// Writes a snapshot now.
  void write(std::uint64_t step, T time, const ParticleStore<T>& particles) {
    require_finite("time", time);
    std::string number = std::to_string(step);
    if (number.size() < 9) number.insert(0, 9 - number.size(), '0');
    const std::string file = stem_ + "_" + number + ".vtp";
    {
      std::ofstream out(directory_ / file);
      write_vtk_particles(out, particles);
      if (!out) throw std::runtime_error("cannot write " + (directory_ / file).string());
    }
    snapshots_.emplace_back(time, file);
    std::ofstream pvd(collection_path());
    pvd << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" "
           "byte_order=\"LittleEndian\">\n  <Collection>\n";
    for (const auto& [t, name] : snapshots_) {
      pvd << "    <DataSet timestep=\"";
      detail::write_number(pvd, t);
      pvd << "\" part=\"0\" file=\"" << name << "\"/>\n";
    }
    pvd << "  </Collection>\n</VTKFile>\n";
    if (!pvd) throw std::runtime_error("cannot write " + collection_path().string());
  }

  [[nodiscard]] std::filesystem::path collection_path() const { return directory_ / (stem_ + ".pvd"); }
  /// (time, file name) of each snapshot written, in order.
  [[nodiscard]] const std::vector<std::pair<T, std::string>>& snapshots() const noexcept {
    return snapshots_;
  }

private:
  std::filesystem::path directory_;
  std::uint64_t every_steps_;
  std::string stem_;
  std::vector<std::pair<T, std::string>> snapshots_;
};

}  // namespace peendem
