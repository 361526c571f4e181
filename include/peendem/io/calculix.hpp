// peendem/io/calculix.hpp: run a peening deck in CalculiX (`ccx`, Debian's calculix-ccx) and
// read the residual stress back: the in-plane components S11, S22 after the last unloading,
// against depth below the peened face, averaged over the peened area. SI units (m, Pa, s).
//
// CalculiX reads Abaqus-style input (`ccx -i NAME` reads NAME.inp) and writes *EL PRINT
// values to NAME.dat as blocks headed "stresses (elem, integ.pnt.,sxx,...) for set SET and
// time T", one line per integration point. POSIX only (runs `ccx` through std::system).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include "peendem/core/error.hpp"
#include "peendem/io/abaqus.hpp"

namespace peendem {

/// Element stresses (Pa) from the last *EL PRINT S block of a .dat file, averaged over each
/// element's integration points: {S11, S22, S33, S12, S13, S23} per element id.
inline std::map<long, Eigen::Matrix<double, 6, 1>> read_calculix_element_stress(std::istream& in) {
  std::map<long, Eigen::Matrix<double, 6, 1>> sums;
  std::map<long, int> counts;
  std::string line;
  bool in_block = false;
  while (std::getline(in, line)) {
    if (line.find("stresses (elem") != std::string::npos) {  // a later block replaces
      sums.clear(), counts.clear(), in_block = true;
      continue;
    }
    if (!in_block) continue;
    // Fields are Fortran E14.7, which need not be separated by blanks ("-1.2E+08-3.4E+08").
    std::vector<double> fields;
    const char* p = line.c_str();
    const char* end = p + line.size();
    while (p < end) {
      while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
      if (p == end) break;
      const char* start = p;
      if (*p == '+') ++p;
      double v = 0;
      const auto r = std::from_chars(p, end, v);
      if (r.ec != std::errc()) {
        fields.clear();
        p = start;
        break;
      }
      fields.push_back(v);
      p = r.ptr;
    }
    if (fields.empty() && p != end) {  // text: the block ended
      in_block = false;
      continue;
    }
    if (fields.size() != 8) continue;  // blank lines inside the block
    const long element = static_cast<long>(fields[0]);
    auto& s = sums.try_emplace(element, Eigen::Matrix<double, 6, 1>::Zero()).first->second;
    for (int c = 0; c < 6; ++c) s[c] += fields[static_cast<std::size_t>(c) + 2];
    ++counts[element];
  }
  for (auto& [element, s] : sums) s /= double(counts[element]);
  return sums;
}

/// In-plane residual stress at one depth below the peened face.
struct ResidualStressPoint {
  double depth_m;
  double s11_pa;
  double s22_pa;
};

/// S11, S22 averaged over the elements of each depth (centroid depth below the face; depths
/// within 1e-6 of the model's depth extent are one layer), shallowest first. Elements missing
/// from `stress` are ignored.
template <class T>
std::vector<ResidualStressPoint> residual_stress_profile(
    const FemMesh<T>& mesh, const std::vector<long>& elements,
    const std::map<long, Eigen::Matrix<double, 6, 1>>& stress) {
  const auto centroids = mesh.element_centroids();
  std::map<long, std::size_t> index;
  for (std::size_t e = 0; e < mesh.elements.size(); ++e) index[mesh.elements[e].id] = e;
  double z_lo = 0, z_hi = 0;
  for (std::size_t i = 0; i < mesh.nodes.size(); ++i) {
    const double z = double(mesh.nodes[i].position.z());
    z_lo = i == 0 ? z : std::min(z_lo, z), z_hi = i == 0 ? z : std::max(z_hi, z);
  }
  const double tolerance = 1e-6 * std::max(z_hi - z_lo, 1e-30);
  std::vector<std::pair<double, Eigen::Vector2d>> samples;  // (depth, S11 S22)
  for (long id : elements) {
    const auto s = stress.find(id);
    const auto e = index.find(id);
    if (s == stress.end() || e == index.end()) continue;
    samples.push_back({double(mesh.surface_z) - double(centroids[e->second].z()),
                       Eigen::Vector2d(s->second[0], s->second[1])});
  }
  std::sort(samples.begin(), samples.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<ResidualStressPoint> profile;
  for (std::size_t i = 0; i < samples.size();) {
    std::size_t j = i;
    double depth = 0;
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    while (j < samples.size() && samples[j].first - samples[i].first <= tolerance)
      depth += samples[j].first, sum += samples[j].second, ++j;
    const double n = double(j - i);
    profile.push_back({depth / n, sum.x() / n, sum.y() / n});
    i = j;
  }
  return profile;
}

/// Writes `depth_m,s11_Pa,s22_Pa` and one line per depth (shortest round-trip numbers).
inline void write_residual_stress_csv(std::ostream& out,
                                      const std::vector<ResidualStressPoint>& profile) {
  out << "depth_m,s11_Pa,s22_Pa\n";
  for (const ResidualStressPoint& p : profile) {
    const double values[] = {p.depth_m, p.s11_pa, p.s22_pa};
    for (int c = 0; c < 3; ++c) {
      char buffer[40];
      const auto r = std::to_chars(buffer, buffer + sizeof buffer, values[c]);
      out.write(buffer, r.ptr - buffer);
      out << (c == 2 ? '\n' : ',');
    }
  }
}

/// True when `command` (default "ccx") is found on PATH.
inline bool calculix_available(const std::string& command = "ccx") {
  const std::string probe = "command -v '" + command + "' >/dev/null 2>&1";
  return std::system(probe.c_str()) == 0;
}

template <class T = double>
struct CalculixRun {
  AbaqusExport<T> deck;          ///< what was written to DIR/peening.inp
  bool ran = false;              ///< ccx was found and started
  bool completed = false;        ///< ccx exited 0 and reported the job finished
  double wall_seconds = 0;       ///< ccx run time
  std::vector<ResidualStressPoint> profile;  ///< empty unless completed
  std::filesystem::path input, log, csv;     ///< DIR/peening.inp, DIR/ccx.log, DIR/residual_stress.csv
};

/// Writes DIR/peening.inp; when `command` is on PATH runs `command -i peening` in DIR
/// (OMP_NUM_THREADS=1: one core), checks it finished (exit status 0 and "Job finished" in
/// DIR/ccx.log), reads DIR/peening.dat and writes DIR/residual_stress.csv. Throws
/// `simulation_error` when ccx ran but did not finish (the message points to the log).
template <class T>
CalculixRun<T> run_calculix(const std::filesystem::path& dir, const StaticModel<T>& model,
                            const std::vector<FemImpact<T>>& impacts,
                            const AbaqusExportOptions<T>& options = {},
                            const std::string& command = "ccx") {
  std::filesystem::create_directories(dir);
  CalculixRun<T> run;
  run.input = dir / "peening.inp";
  run.log = dir / "ccx.log";
  run.csv = dir / "residual_stress.csv";
  {
    std::ofstream out(run.input);
    run.deck = write_abaqus_input(out, model, impacts, options);
    if (!out) throw std::runtime_error("cannot write " + run.input.string());
  }
  if (!calculix_available(command)) return run;
  // Single quotes keep the path literal; an embedded quote becomes '\''.
  std::string quoted = "'";
  for (char c : std::filesystem::absolute(dir).string()) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  quoted += "'";
  const std::string shell = "cd " + quoted + " && rm -f peening.dat peening.sta && OMP_NUM_THREADS=1 '" +
                            command + "' -i peening > ccx.log 2>&1";
  run.ran = true;
  const auto start = std::chrono::steady_clock::now();
  const int status = std::system(shell.c_str());
  run.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::ifstream log(run.log);
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  run.completed = status == 0 && text.find("Job finished") != std::string::npos &&
                  std::filesystem::exists(dir / "peening.sta");
  if (!run.completed)
    throw simulation_error("ccx did not finish " + run.input.string() + " (exit status " +
                           std::to_string(status) + "); see " + run.log.string() + " and " +
                           (dir / "peening.sta").string());
  std::ifstream dat(dir / "peening.dat");
  run.profile = residual_stress_profile(model.mesh, run.deck.output_elements,
                                        read_calculix_element_stress(dat));
  std::ofstream csv(run.csv);
  write_residual_stress_csv(csv, run.profile);
  return run;
}

}  // namespace peendem
