// shot_peening: the paper's shot-peening scene (Murugaratnam & Utili), configurable by a TOML
// file and flags, reporting what the paper reports. SI units except where a key says otherwise
// (mass_flow in kg/min, angle in degrees).
//
//   shot_peening [scene.toml] [--velocity V] [--angle DEG] [--distance M] [--nozzle-diameter M]
//                [--mass-flow KG_PER_MIN] [--restitution fixed|table|hardening] [--cor E]
//                [--shot-shot-cor E] [--friction MU] [--shots N] [--dt-fraction F] [--seed S]
//                [--no-shot-shot] [--out DIR] [--plots] [--json]
//
// The options, the scene and the settings the paper leaves open: examples/common/scene_options.hpp;
// the run, its observers (coverage on the nozzle footprint) and the JSON summary:
// examples/common/scene_run.hpp.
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

#include "exit_code.hpp"
#include "gnuplot.hpp"
#include "scene_options.hpp"
#include "scene_run.hpp"

namespace {

using namespace peendem;
using namespace peendem_examples;

using Results = SceneResults;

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
  // The coverage is measured for --out only (the summary does not report it).
  const Results r = run_configured_scene(c, scene, plots, true, !c.out.empty());

  const nlohmann::json j = summary_json(c, scene, r);
  if (!c.out.empty()) {
    const std::filesystem::path dir(c.out);
    std::filesystem::create_directories(dir);
    // impacts.csv was streamed during the run (scene_run.hpp, OutImpactStream).
    std::ofstream summary(dir / "summary.json");
    summary << j.dump(2) << '\n';
    std::ofstream coverage(dir / "coverage.csv");
    coverage << r.coverage_csv;
    std::ofstream map(dir / "coverage_map.csv");
    map << r.coverage_map_csv;
    if (!summary || !coverage || !map)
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
              << c.dt_fraction << " T_R), "
              << (c.multi_rate == 0 ? std::string("every shot every step")
                                    : "multi-rate x" + std::to_string(c.multi_rate) +
                                          (c.ballistic_jumps ? "" : " without ballistic jumps"))
              << ", no gravity\n"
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
  return exit_code_of("shot_peening", [&] { return run(argc, argv); });
}
