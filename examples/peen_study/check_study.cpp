// peen_study_check: the test of a peen_study output directory against independent values.
//
//   peen_study_check DIR SHOT_PEENING [--shot-size]
//
// For every row of DIR/runs.csv it runs SHOT_PEENING with the row's keys as flags and --json,
// and checks each figure of that JSON object (without settings and wall_seconds) against the
// row: counts exactly, reals to 1e-9 relative. For every row of DIR/summary.csv it recomputes
// the mean over the point's runs, checks ci95_low <= mean <= ci95_high, and with two seeds the
// half-width against the closed form t_0.975(1 dof) = tan(0.475 pi), s / sqrt(2) = |x1 - x2| / 2.
// With --shot-size (a study of >= 2 shot diameters, fixed CoR, angle 90, no shot-shot contacts)
// also, per row: the mass per shot shot_mass_kg / shots_emitted equals rho pi d^3 / 6 (steel,
// 7800 kg/m^3) to 1e-12, one shot-target collision per shot and none shot-shot, and the energy
// lost per shot equals m v_i^2 (1 - e^2) / 2 to 1e-4 (the integrated contact's CoR; measured
// 4e-6 at 0.4 and 0.8 mm).
// Prints what it checked; exit 1 on the first mismatch.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

namespace {

using Table = std::vector<std::map<std::string, std::string>>;

Table read_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  const auto split = [](const std::string& line) {
    std::vector<std::string> fields;
    std::stringstream s(line);
    std::string f;
    while (std::getline(s, f, ',')) fields.push_back(f);
    if (!line.empty() && line.back() == ',') fields.emplace_back();
    return fields;
  };
  std::string line;
  std::getline(in, line);
  const auto header = split(line);
  Table rows;
  while (std::getline(in, line)) {
    const auto fields = split(line);
    if (fields.size() != header.size())
      throw std::runtime_error(path + ": a row with " + std::to_string(fields.size()) + " fields, header " +
                               std::to_string(header.size()));
    std::map<std::string, std::string> row;
    for (std::size_t i = 0; i < header.size(); ++i) row[header[i]] = fields[i];
    rows.push_back(row);
  }
  return rows;
}

std::string run_command(const std::string& command) {
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) throw std::runtime_error("cannot run " + command);
  std::string out;
  char buffer[4096];
  while (std::size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) out.append(buffer, n);
  if (pclose(pipe) != 0) throw std::runtime_error("failed: " + command);
  return out;
}

bool close(double a, double b, double relative) {
  return std::abs(a - b) <= relative * std::max(std::abs(a), std::abs(b));
}

std::string text(double v) {
  std::ostringstream out;
  out.precision(12);
  out << v;
  return out.str();
}

/// The --shot-size checks (see the file comment); throws on a mismatch.
void check_shot_size(const Table& runs) {
  std::map<double, double> rate;  // shot diameter -> shots per second at the mass flow
  for (const auto& row : runs) {
    const std::string run = "run " + row.at("run") + ": ";
    if (row.at("no_shot_shot") != "true" || row.at("restitution") != "fixed" || std::stod(row.at("angle")) != 90)
      throw std::runtime_error(run + "--shot-size needs no_shot_shot, a fixed CoR and angle 90");
    const double d = std::stod(row.at("shot_diameter")), shots = std::stod(row.at("shots_emitted"));
    const double mass = 7800 * std::numbers::pi / 6 * d * d * d;
    const double per_shot = std::stod(row.at("shot_mass_kg")) / shots;
    if (!close(per_shot, mass, 1e-12))
      throw std::runtime_error(run + "mass per shot " + text(per_shot) + " kg, rho pi d^3 / 6 = " +
                               text(mass));
    if (std::stod(row.at("shot_target_collisions")) != shots || std::stod(row.at("shot_shot_collisions")) != 0)
      throw std::runtime_error(run + "expected one shot-target collision per shot and no shot-shot one");
    const double v = std::stod(row.at("velocity")), e = std::stod(row.at("cor"));
    const double energy = std::stod(row.at("energy_loss_shot_target_J")) / shots;
    const double expected = 0.5 * mass * v * v * (1 - e * e);
    if (!close(energy, expected, 1e-4))
      throw std::runtime_error(run + "energy lost per shot " + text(energy) + " J, m v^2 (1 - e^2) / 2 = " +
                               text(expected));
    rate[d] = std::stod(row.at("mass_flow")) / 60 / per_shot;
  }
  if (rate.size() < 2) throw std::runtime_error("--shot-size: fewer than two shot diameters");
  std::cout << "peen_study_check --shot-size: " << runs.size() << " runs: mass per shot rho pi d^3 / 6, one "
            << "impact per shot, energy per shot m v^2 (1 - e^2) / 2; shots per second at the mass flow:";
  for (const auto& [d, r] : rate) std::cout << " d " << d << " m: " << r;
  std::cout << '\n';
}

int check(const std::string& dir, const std::string& program, bool shot_size) {
  const Table runs = read_csv(dir + "/runs.csv"), summary = read_csv(dir + "/summary.csv");
  if (shot_size) check_shot_size(runs);
  std::size_t figures_checked = 0;
  for (const auto& row : runs) {
    // shot_peening's region of influence is one shot diameter; it has no flag for another.
    if (!close(std::stod(row.at("influence_radius")), std::stod(row.at("shot_diameter")), 1e-12))
      throw std::runtime_error("run " + row.at("run") + ": shot_peening has no influence_radius flag");
    std::string command = "'" + program + "' --json";
    const std::map<std::string, std::string> flags{
        {"velocity", "--velocity"},       {"angle", "--angle"},       {"distance", "--distance"},
        {"nozzle_diameter", "--nozzle-diameter"}, {"shot_diameter", "--shot-diameter"},
        {"mass_flow", "--mass-flow"},
        {"restitution", "--restitution"}, {"cor", "--cor"},           {"shot_shot_cor", "--shot-shot-cor"},
        {"friction", "--friction"},       {"dt_fraction", "--dt-fraction"}, {"shots", "--shots"},
        {"multi_rate", "--multi-rate"},   {"resolved_steps", "--resolved-steps"},
        {"seed", "--seed"}};
    for (const auto& [column, flag] : flags) command += " " + flag + " " + row.at(column);
    if (row.at("no_shot_shot") == "true") command += " --no-shot-shot";
    const auto json = nlohmann::json::parse(run_command(command + " 2>/dev/null"));
    for (const auto& [name, value] : json.items()) {
      if (name == "settings" || name == "wall_seconds") continue;
      const std::string& field = row.at(name);  // throws when runs.csv lacks a figure
      const bool match = value.is_null() ? field.empty()
                         : value.is_number_integer() ? !field.empty() && std::stod(field) == value.get<double>()
                                                     : !field.empty() && close(std::stod(field), value.get<double>(), 1e-9);
      if (!match) {
        std::cerr << "run " << row.at("run") << ": " << name << " = " << field << " in runs.csv, "
                  << value.dump() << " from: " << command << '\n';
        return 1;
      }
      ++figures_checked;
    }
  }
  std::size_t means_checked = 0, closed_forms = 0;
  const double t1 = std::tan(0.475 * std::numbers::pi);
  for (const auto& point : summary) {
    std::vector<const std::map<std::string, std::string>*> members;
    for (const auto& row : runs)
      if (row.at("point") == point.at("point")) members.push_back(&row);
    for (const auto& [column, text] : point) {
      const auto at = column.rfind("_mean");
      if (at == std::string::npos || at + 5 != column.size()) continue;
      const std::string figure = column.substr(0, at);
      std::vector<double> xs;
      for (const auto* row : members)
        if (!row->at(figure).empty()) xs.push_back(std::stod(row->at(figure)));
      if (xs.empty()) {
        if (!text.empty()) return std::cerr << figure << ": a mean without values\n", 1;
        continue;
      }
      double sum = 0;
      for (double x : xs) sum += x;
      const double mean = sum / double(xs.size()), written = std::stod(text);
      if (!close(mean, written, 1e-12) && std::abs(mean - written) > 1e-300)
        return std::cerr << figure << ": mean " << written << ", recomputed " << mean << '\n', 1;
      ++means_checked;
      if (xs.size() < 2) continue;
      const double lo = std::stod(point.at(figure + "_ci95_low")), hi = std::stod(point.at(figure + "_ci95_high"));
      if (!(lo <= written && written <= hi))
        return std::cerr << figure << ": CI [" << lo << ", " << hi << "] misses the mean " << written << '\n', 1;
      if (xs.size() == 2) {
        const double half = t1 * std::abs(xs[0] - xs[1]) / 2;
        if (!(std::abs(0.5 * (hi - lo) - half) <= 1e-9 * std::max(half, std::abs(mean)) + 1e-300))
          return std::cerr << figure << ": CI half-width " << 0.5 * (hi - lo) << ", closed form " << half << '\n', 1;
        ++closed_forms;
      }
    }
  }
  std::cout << "peen_study_check: " << runs.size() << " runs, " << figures_checked
            << " figures equal to shot_peening --json; " << summary.size() << " points, " << means_checked
            << " means recomputed, " << closed_forms << " CI half-widths equal to the closed form\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const bool shot_size = argc == 4 && std::string(argv[3]) == "--shot-size";
  if (argc != 3 && !shot_size) {
    std::cerr << "usage: peen_study_check DIR SHOT_PEENING [--shot-size]\n";
    return 2;
  }
  try {
    return check(argv[1], argv[2], shot_size);
  } catch (const std::exception& e) {
    std::cerr << "peen_study_check: " << e.what() << '\n';
    return 1;
  }
}
