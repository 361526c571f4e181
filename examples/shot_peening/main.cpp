// shot_peening: the paper's shot-peening scene (Murugaratnam & Utili), configurable by a TOML
// file and flags, reporting what the paper reports. SI units except where a key says otherwise
// (mass_flow in kg/min, angle in degrees).
//
//   shot_peening [scene.toml] [--velocity V] [--angle DEG] [--distance M] [--nozzle-diameter M]
//                [--mass-flow KG_PER_MIN] [--restitution fixed|table|hardening] [--cor E]
//                [--shot-shot-cor E] [--friction MU] [--shots N] [--dt-fraction F] [--seed S]
//                [--no-shot-shot] [--out DIR] [--plots] [--json]
//
// The options, the scene and the settings the paper leaves open: examples/common/scene_options.hpp.
// Coverage is measured on the nozzle's footprint on the top face (the ellipse's bounding
// rectangle, clipped to the face), dents of the Hertz contact radius at each impact's peak force.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "gnuplot.hpp"
#include "peendem/io/coverage.hpp"
#include "peendem/observe/impact_log.hpp"
#include "peendem/observe/speed_windows.hpp"
#include "peendem/observe/statistics.hpp"
#include "scene_options.hpp"

namespace {

using namespace peendem;
using namespace peendem_examples;

struct Results {
  std::size_t shots_emitted = 0, shot_target = 0, shot_shot = 0;
  double energy_target = 0, energy_shot = 0, mean_speed = 0, mean_normal_speed = 0;
  double retained_fraction = 0, simulated_seconds = 0, wall_seconds = 0;
  std::uint64_t particle_steps = 0, steps = 0;
  std::optional<std::size_t> steady_state;
  std::string csv, coverage_csv, coverage_map_csv;
  std::string coverage_plot_matrix;  ///< the map max-pooled to <= 300 pixels a side (gnuplot)
  double plot_u_min = 0, plot_v_min = 0, plot_pixel = 0;
  double final_coverage = 0;
  std::vector<double> impact_speeds;  ///< v_imp in impact order (with --plots)
};

/// The coverage area: the bounding rectangle of the nozzle's footprint on the face (an ellipse
/// of semi-axes r_n / sin(angle) along the travel direction x and r_n across), clipped to the face.
struct Footprint {
  double along, across, cell;
};
Footprint footprint(const Config& c) {
  const double r = 0.5 * c.nozzle_diameter;
  return {std::min(15e-3, r / std::sin(c.angle * std::numbers::pi / 180.0)), std::min(15e-3, r),
          10e-6};  // cell ~1/10 of a dent radius at 100 m/s
}
CoverageMap<double> footprint_map(const Config& c) {
  const Footprint f = footprint(c);
  return CoverageMap<double>(-f.along, f.along, -f.across, f.across, f.cell);
}

/// The dent counts max-pooled over k x k cells, k such that no side exceeds 300 pixels (a
/// full-resolution image of ~10^6 cells takes gnuplot tens of seconds), as a gnuplot matrix:
/// one line per pixel row (v), blank-separated counts.
std::string pooled_matrix(const CoverageMap<double>& map, std::size_t& k) {
  k = std::max<std::size_t>(1, (std::max(map.cells_u(), map.cells_v()) + 299) / 300);
  const std::size_t nu = (map.cells_u() + k - 1) / k, nv = (map.cells_v() + k - 1) / k;
  std::vector<std::uint32_t> pooled(nu * nv, 0);
  for (std::size_t j = 0; j < map.cells_v(); ++j)
    for (std::size_t i = 0; i < map.cells_u(); ++i) {
      std::uint32_t& p = pooled[(j / k) * nu + i / k];
      p = std::max(p, map.counts()[j * map.cells_u() + i]);
    }
  std::ostringstream out;
  for (std::size_t j = 0; j < nv; ++j)
    for (std::size_t i = 0; i < nu; ++i) out << pooled[j * nu + i] << (i + 1 == nu ? '\n' : ' ');
  return out.str();
}

template <class Restitution, class Pairs>
Results run_scene(const Config& c, const Scene& scene, Restitution restitution, Pairs pairs,
                  bool plots) {
  Simulation sim(scene.settings, HertzMindlinExact{}, std::move(restitution), std::move(pairs),
                 CircularNozzle<double>(scene.nozzle), ImpactLog<double>{}, CollisionCounter{},
                 EnergyDissipation<double>{}, ImpactSpeedStatistics<double>(c.velocity),
                 ImpactSpeedWindows<double>(c.velocity),
                 CoverageHistory<double>(footprint_map(c), shot_target_pair(scene)));
  TerminalProgress progress(c.shots, [](const auto& s) {
    return s.template observer<CollisionCounter>().shot_target;
  });
  const auto start = std::chrono::steady_clock::now();
  sim.run({}, progress);
  progress.finish();
  Results r;
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto& counts = sim.template observer<CollisionCounter>();
  const auto& energy = sim.template observer<EnergyDissipation<double>>();
  const auto& speeds = sim.template observer<ImpactSpeedStatistics<double>>();
  const auto& coverage = sim.template observer<CoverageHistory<double>>();
  r.shots_emitted = sim.shots_emitted();
  r.shot_target = counts.shot_target;
  r.shot_shot = counts.shot_shot;
  r.energy_target = energy.shot_target;
  r.energy_shot = energy.shot_shot;
  r.mean_speed = speeds.mean_impact_speed();
  r.mean_normal_speed = speeds.mean_normal_impact_speed();
  r.retained_fraction = speeds.retained_speed_fraction();
  r.steady_state = sim.template observer<ImpactSpeedWindows<double>>().steady_state_impact_number();
  r.simulated_seconds = sim.time();
  r.particle_steps = sim.particle_steps();
  r.steps = sim.steps();
  r.final_coverage = coverage.map().covered_fraction();
  if (!c.out.empty()) {
    std::ostringstream csv, cov, map;
    sim.template observer<ImpactLog<double>>().write_csv(csv);
    coverage.write_csv(cov);
    coverage.map().write_map_csv(map);
    r.csv = csv.str(), r.coverage_csv = cov.str(), r.coverage_map_csv = map.str();
  }
  if (plots) {
    std::size_t k = 1;
    r.coverage_plot_matrix = pooled_matrix(coverage.map(), k);
    const Footprint f = footprint(c);
    r.plot_u_min = -f.along, r.plot_v_min = -f.across, r.plot_pixel = double(k) * f.cell;
  }
  if (plots)
    for (const auto& m : sim.template observer<ImpactLog<double>>().records())
      r.impact_speeds.push_back(m.impact_speed);
  return r;
}

/// Histogram of v_imp / v_i in bins of 0.05 centred on 0, 0.05, ..., 1.2 (so v_imp = v_i sits
/// mid-bin; the last bin takes everything above), as a probability density.
std::vector<double> speed_histogram(const std::vector<double>& speeds, std::size_t first,
                                    std::size_t last, double velocity) {
  constexpr double width = 0.05;
  std::vector<double> density(25, 0.0);
  for (std::size_t i = first; i < last; ++i) {
    const double x = speeds[i] / velocity;
    const auto bin = static_cast<std::size_t>(std::max(0.0, x / width + 0.5));
    density[std::min(bin, density.size() - 1)] += 1;
  }
  if (last > first)
    for (double& d : density) d /= double(last - first) * width;
  return density;
}

/// DIR/speed_windows.{csv,gp,png}, DIR/speed_histogram.{csv,gp,png},
/// DIR/coverage_map.{gp,png} (from coverage_map_plot.txt), DIR/coverage.{gp,png}. Returns the
/// PNGs made.
std::vector<std::string> write_plots(const Config& c, const Results& r,
                                     const std::filesystem::path& dir) {
  const bool run = gnuplot_available();
  std::vector<std::string> made;
  const auto plot = [&](const std::string& name, const std::string& body) {
    if (write_and_run_gnuplot(dir, name, gnuplot_png_terminal(name + ".png") + body, run))
      made.push_back((dir / (name + ".png")).string());
  };
  const std::size_t n = r.impact_speeds.size();
  const std::string angle = std::to_string(int(std::lround(c.angle)));
  // Successive windows of equal impact count (up to 6, at least 50 impacts each).
  const std::size_t windows = std::clamp<std::size_t>(n / 50, 1, 6);
  {
    std::ofstream out(dir / "speed_windows.csv");
    out << "ratio";
    for (std::size_t w = 0; w < windows; ++w)
      out << ",impacts " << w * n / windows + 1 << "-" << (w + 1) * n / windows;
    out << '\n';
    std::vector<std::vector<double>> h;
    for (std::size_t w = 0; w < windows; ++w)
      h.push_back(speed_histogram(r.impact_speeds, w * n / windows, (w + 1) * n / windows, c.velocity));
    for (std::size_t b = 0; b < 25; ++b) {
      out << b * 0.05;
      for (std::size_t w = 0; w < windows; ++w) out << ',' << h[w][b];
      out << '\n';
    }
    std::ofstream all(dir / "speed_histogram.csv");
    all << "ratio,density\n";
    const auto whole = speed_histogram(r.impact_speeds, 0, n, c.velocity);
    for (std::size_t b = 0; b < 25; ++b) all << b * 0.05 << ',' << whole[b] << '\n';
    std::ofstream matrix(dir / "coverage_map_plot.txt");
    matrix << r.coverage_plot_matrix;
  }
  const auto mm = [](double metres) { return std::to_string(metres * 1e3); };
  plot("speed_windows",
       "set title 'v_imp / v_i as impacts accumulate (" + std::to_string(n) + " impacts, angle " +
           angle + " deg)'\nset xlabel 'v_imp / v_i'\nset ylabel 'probability density'\n"
           "set key top left\nset xrange [-0.025:1.225]\nset style data linespoints\n"
           "plot for [k=2:" + std::to_string(windows + 1) +
           "] 'speed_windows.csv' using 1:k title columnheader(k) lw 2\n");
  plot("speed_histogram",
       "set title 'v_imp / v_i, angle of attack " + angle + " deg (" + std::to_string(n) +
           " impacts; examples/shot_peening/angle_study.sh compares angles)'\n"
           "set xlabel 'v_imp / v_i'\nset ylabel 'probability density'\nset xrange [-0.025:1.225]\n"
           "set style fill solid 0.5 border -1\nset boxwidth 0.05\n"
           "plot 'speed_histogram.csv' using 1:2 skip 1 with boxes notitle\n");
  plot("coverage_map",
       "set title sprintf('dents per point, coverage %.3f of the nozzle footprint', " +
           std::to_string(r.final_coverage) + ")\nset xlabel 'x (mm)'\nset ylabel 'y (mm)'\n"
           "set size ratio -1\nset autoscale fix\nset cblabel 'dents'\nset palette defined (0 'white', 1 '#9ecae1', "
           "4 '#08519c', 8 'black')\n"
           "set datafile separator whitespace\n"
           "plot 'coverage_map_plot.txt' matrix using (" + mm(r.plot_u_min) + " + ($1 + 0.5) * " +
           mm(r.plot_pixel) + "):(" + mm(r.plot_v_min) + " + ($2 + 0.5) * " + mm(r.plot_pixel) +
           "):3 with image notitle\n");
  plot("coverage",
       "set title 'coverage of the nozzle footprint'\nset xlabel 'time (ms)'\n"
       "set ylabel 'covered fraction'\nset yrange [0:1]\nset key bottom right\n"
       "plot 'coverage.csv' using ($1*1e3):3 skip 1 with lines lw 2 title 'coverage'\n");
  if (!run)
    std::cerr << "shot_peening: gnuplot not found: wrote the .gp scripts and their data to "
              << dir.string() << " but no PNGs (install gnuplot and run them there)\n";
  return made;
}

int run(int argc, char** argv) {
  CLI::App app{"The paper's shot-peening scene (Murugaratnam & Utili) with peendem"};
  SceneFlags scene_flags(app, "write DIR/impacts.csv, DIR/summary.json, DIR/coverage.csv and "
                              "DIR/coverage_map.csv");
  bool plots = false;
  app.add_flag("--plots", plots, "with --out: gnuplot PNGs (speed distributions, coverage map)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  const Config c = scene_flags.resolve();
  if (plots && c.out.empty()) throw config_error("plots: needs an output directory (--out DIR)");
  const Scene scene = build_scene(c);
  const Results r = with_scene_policies(c, scene, [&](auto restitution, auto pairs) {
    return run_scene(c, scene, std::move(restitution), std::move(pairs), plots);
  });

  nlohmann::json j;
  j["shots_emitted"] = r.shots_emitted;
  j["shot_target_collisions"] = r.shot_target;
  j["shot_shot_collisions"] = r.shot_shot;
  j["energy_loss_shot_target_J"] = r.energy_target;
  j["energy_loss_shot_shot_J"] = r.energy_shot;
  j["mean_impact_velocity_m_s"] = r.mean_speed;  // NaN (no impact) is written as null
  j["mean_normal_impact_velocity_m_s"] = r.mean_normal_speed;
  j["fraction_impacts_ge_90pct_vi"] = r.retained_fraction;
  // Windows of 500 impacts whose mean v_imp / v_i moves by <= 2 % (observe/speed_windows.hpp).
  if (r.steady_state) j["steady_state_impact_number"] = *r.steady_state;
  else j["steady_state_impact_number"] = nullptr;
  j["simulated_seconds"] = r.simulated_seconds;
  j["particle_steps"] = r.particle_steps;
  j["steps"] = r.steps;
  j["wall_seconds"] = r.wall_seconds;
  j["settings"] = settings_json(c, scene);
  if (!c.out.empty()) {
    const std::filesystem::path dir(c.out);
    std::filesystem::create_directories(dir);
    std::ofstream csv(dir / "impacts.csv");
    csv << r.csv;
    std::ofstream summary(dir / "summary.json");
    summary << j.dump(2) << '\n';
    std::ofstream coverage(dir / "coverage.csv");
    coverage << r.coverage_csv;
    std::ofstream map(dir / "coverage_map.csv");
    map << r.coverage_map_csv;
    if (!csv || !summary || !coverage || !map)
      throw config_error("out: could not write to " + dir.string());
  }
  if (plots)
    for (const std::string& png : write_plots(c, r, std::filesystem::path(c.out)))
      std::cerr << "shot_peening: wrote " << png << '\n';
  if (c.json) {
    std::cout << j.dump() << '\n';
  } else {
    const auto& settings = scene.settings;
    std::cout << "shot_peening: v_i " << c.velocity << " m/s, angle " << c.angle
              << " deg, distance " << c.distance << " m, nozzle " << c.nozzle_diameter
              << " m, " << c.mass_flow << " kg/min, restitution " << c.restitution
              << (c.restitution == "fixed" ? " " + std::to_string(c.cor) : std::string())
              << ", shot-shot " << c.shot_shot_cor << (c.no_shot_shot ? " (off)" : "")
              << ", friction " << c.friction << ", dt " << settings.time_step << " s ("
              << c.dt_fraction << " T_R), no gravity\n"
              << "shots emitted                 " << r.shots_emitted << '\n'
              << "shot-target collisions        " << r.shot_target << '\n'
              << "shot-shot collisions          " << r.shot_shot << '\n'
              << "energy lost shot-target (J)   " << r.energy_target << '\n'
              << "energy lost shot-shot (J)     " << r.energy_shot << '\n'
              << "mean impact velocity (m/s)    " << r.mean_speed << '\n'
              << "mean normal impact vel. (m/s) " << r.mean_normal_speed << '\n'
              << "impacts at >= 0.9 v_i         " << r.retained_fraction << '\n'
              << "steady state from impact no.  "
              << (r.steady_state ? std::to_string(*r.steady_state) : std::string("not reached"))
              << '\n'
              << "simulated time (s)            " << r.simulated_seconds << '\n'
              << "particle steps                " << r.particle_steps << '\n'
              << "wall time (s)                 " << r.wall_seconds << '\n';
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {  // peendem::invalid_argument, config_error, I/O
    std::cerr << "shot_peening: error: " << e.what() << '\n';
  }
  return 2;
}
