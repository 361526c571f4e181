// peen_to_fem: DEM to FEM end to end. Runs the shot-peening scene (shot_peening's scene and
// flags), takes the shot-target impacts on a window of the top face around the nozzle's aim
// point, writes a CalculiX / Abaqus deck for a graded C3D8 block under that window
// (io/abaqus.hpp, io/abaqus_mesh.hpp), runs `ccx` when it is on PATH, and writes the in-plane
// residual stress against depth, averaged over the centre of the window (io/calculix.hpp), as
// CSV and, with gnuplot on PATH, as a PNG. SI units (m, N, Pa, s).
//
//   peen_to_fem [scene.toml] [shot_peening's scene flags] --out DIR [--shots N]
//               [--block-size M] [--block-depth M] [--elements-xy N] [--elements-z N]
//               [--grading R] [--separation M] [--profile-size M] [--no-ccx]
//
// Frame: the scene's target is the 30 mm cube with its top face at z = 0, normal +z, which is
// the FE frame already (abaqus_mesh.hpp); impacts on the cube's sides are not on the block.
// The block models the window only: its sides are free and shots outside the window are
// ignored, so the profile is taken over a central square of the window (by default half its
// edge), away from the free sides.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "exit_code.hpp"
#include "gnuplot.hpp"
#include "peendem/io/abaqus.hpp"
#include "peendem/io/abaqus_mesh.hpp"
#include "peendem/io/calculix.hpp"
#include "peendem/observe/impact_log.hpp"
#include "peendem/observe/statistics.hpp"
#include "scene_options.hpp"

namespace {

using namespace peendem;
using namespace peendem_examples;

/// peen_to_fem's own defaults over the shared default scene: a DEM run short enough for a FE
/// model of every impact on the window.
constexpr const char* program_defaults = "shots = 50\n";

struct FemFlags {
  double block_size = 2.4e-3;   ///< m, in-plane edge of the block (and of the impact window)
  double block_depth = 2e-3;  ///< m
  int elements_xy = 12;
  int elements_z = 8;
  double grading = 1.4;        ///< layer thickness ratio, top layer thinnest
  double separation = 0;       ///< m; 0: 4 x the largest load radius (io/abaqus.hpp)
  double profile_size = 0;     ///< m, edge of the central square the profile averages; 0: half the block
  bool no_ccx = false;
};

struct DemResult {
  std::vector<TargetImpact<double>> impacts;
  std::size_t shots_emitted = 0, shot_target = 0, shot_shot = 0;
  double mean_speed = 0, simulated_seconds = 0, wall_seconds = 0;
};

template <class Restitution, class Pairs>
DemResult run_dem(const Config& c, const Scene& scene, Restitution restitution, Pairs pairs) {
  Simulation sim(scene.settings, HertzMindlinExact{}, std::move(restitution), std::move(pairs),
                 CircularNozzle<double>(scene.nozzle), ImpactLog<double>{}, CollisionCounter{},
                 ImpactSpeedStatistics<double>(c.velocity));
  TerminalProgress progress(c.shots, [](const auto& s) {
    return s.template observer<CollisionCounter>().shot_target;
  });
  const auto start = std::chrono::steady_clock::now();
  sim.run({}, progress);
  progress.finish();
  DemResult r;
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.impacts = sim.template observer<ImpactLog<double>>().records();
  r.shots_emitted = sim.shots_emitted();
  r.shot_target = sim.template observer<CollisionCounter>().shot_target;
  r.shot_shot = sim.template observer<CollisionCounter>().shot_shot;
  r.mean_speed = sim.template observer<ImpactSpeedStatistics<double>>().mean_impact_speed();
  r.simulated_seconds = sim.time();
  return r;
}

std::string plot_script() {
  return gnuplot_png_terminal("residual_stress.png", 720, 540) +
         "set title 'in-plane residual stress under the peened area (CalculiX)'\n"
         "set xlabel 'depth below the peened face (mm)'\n"
         "set ylabel 'residual stress (MPa)'\n"
         "set grid\nset key bottom right\nset xzeroaxis lt -1\n"
         "plot 'residual_stress.csv' using ($1*1e3):($2*1e-6) skip 1 with linespoints lw 2 "
         "pt 7 title 'S11 (x)', \\\n"
         "     '' using ($1*1e3):($3*1e-6) skip 1 with linespoints lw 2 pt 5 title 'S22 (y)'\n";
}

int run(int argc, char** argv) {
  CLI::App app{"DEM shot peening to a CalculiX residual-stress profile with peendem"};
  SceneFlags scene_flags(app, "output directory (required): peening.inp, residual_stress.csv, "
                              "residual_stress.png, impacts.csv, summary.json");
  FemFlags fem;
  app.add_option("--block-size", fem.block_size,
                 "in-plane edge of the FE block and of the impact window (m)")->capture_default_str();
  app.add_option("--block-depth", fem.block_depth, "depth of the FE block (m)")->capture_default_str();
  app.add_option("--elements-xy", fem.elements_xy, "elements along each in-plane edge")->capture_default_str();
  app.add_option("--elements-z", fem.elements_z, "element layers through the depth")->capture_default_str();
  app.add_option("--grading", fem.grading,
                 "thickness ratio of successive layers from the face (1 = uniform)")->capture_default_str();
  app.add_option("--separation", fem.separation,
                 "impacts closer than this (m) go to different load steps; 0: 4 load radii")->capture_default_str();
  app.add_option("--profile-size", fem.profile_size,
                 "edge (m) of the central square the profile is averaged over; 0: half the block")
      ->capture_default_str();
  app.add_flag("--no-ccx", fem.no_ccx, "write DIR/peening.inp only, do not run ccx");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  const Config c = scene_flags.resolve(program_defaults);
  if (c.out.empty()) throw config_error("out: an output directory is required (--out DIR)");
  require_in("block_size", fem.block_size, 0.0, bound::open, 30e-3, bound::closed);
  require_in("block_depth", fem.block_depth, 0.0, bound::open, 30e-3, bound::closed);
  require_non_negative("separation", fem.separation);
  require_in("profile_size", fem.profile_size, 0.0, bound::closed, fem.block_size, bound::closed);
  BlockTarget<double> block;
  block.length_x = block.length_y = fem.block_size;
  block.depth = fem.block_depth;
  block.elements_x = block.elements_y = fem.elements_xy;
  block.elements_z = fem.elements_z;
  block.grading_ratio = fem.grading;
  block.validate();  // names elements_x / grading_ratio etc. on bad values

  const std::filesystem::path dir(c.out);
  std::filesystem::create_directories(dir);
  const auto wall_start = std::chrono::steady_clock::now();

  // 1. DEM.
  const Scene scene = build_scene(c);
  std::cerr << "peen_to_fem: DEM: " << c.shots << " shots at " << c.velocity << " m/s, angle "
            << c.angle << " deg ...\n";
  const DemResult dem = with_scene_policies(c, scene, [&](auto restitution, auto pairs) {
    return run_dem(c, scene, std::move(restitution), std::move(pairs));
  });
  {
    ImpactLog<double> log;
    for (const auto& m : dem.impacts) log.on_target_impact(m);
    std::ofstream csv(dir / "impacts.csv");
    log.write_csv(csv);
  }

  // 2. Impacts on the window, in the FE frame (top face z = 0, normal +z: the scene's frame).
  const PairProperties<double> pair = shot_target_pair(scene);
  const double half = 0.5 * fem.block_size;
  const double on_face = 1e-9 * scene.shot_radius;
  std::vector<FemImpact<double>> impacts;
  for (const auto& m : dem.impacts)
    if (std::abs(m.point.z()) <= on_face && std::abs(m.point.x()) <= half &&
        std::abs(m.point.y()) <= half)
      impacts.push_back(fem_impact_from_record(m, pair));
  std::cerr << "peen_to_fem: DEM done in " << dem.wall_seconds << " s: " << dem.shots_emitted
            << " shots, " << dem.shot_target << " shot-target impacts, " << impacts.size()
            << " on the " << fem.block_size * 1e3 << " mm window\n";
  if (impacts.empty())
    throw config_error("no impact landed on the " + std::to_string(fem.block_size) +
                       " m window around the aim point; raise --shots or --block-size");

  // 3. The deck, and CalculiX.
  const StaticModel<double> model = block_static_model(block);
  AbaqusExportOptions<double> options;
  options.separation_m = fem.separation;
  const double profile_half = fem.profile_size > 0 ? fem.profile_size / 2 : half / 2;
  options.peened_area = PeenedArea<double>{-profile_half, profile_half, -profile_half, profile_half};
  {  // a load circle narrower than the node spacing puts the whole force on one node: a point
     // load, under which the plastic Newton iterations of ccx diverge
    double smallest = INFINITY, largest = 0;
    for (const auto& m : impacts) {
      smallest = std::min(smallest, load_radius(m, options));
      largest = std::max(largest, load_radius(m, options));
    }
    const double spacing = fem.block_size / fem.elements_xy;
    if (spacing > largest)
      std::cerr << "peen_to_fem: warning: node spacing " << spacing * 1e3
                << " mm exceeds every load radius (" << smallest * 1e3 << " to " << largest * 1e3
                << " mm): each impact loads one node and ccx may not converge; use more "
                   "--elements-xy or a smaller --block-size\n";
  }
  const bool have_ccx = !fem.no_ccx && calculix_available();
  CalculixRun<double> fe;
  if (have_ccx) {
    AbaqusExport<double> deck;
    {  // the grouping first, for the progress line; run_calculix writes the same deck again
      std::ostringstream sink;
      deck = write_abaqus_input(sink, model, impacts, options);
    }
    std::cerr << "peen_to_fem: CalculiX: " << model.mesh.elements.size() << " C3D8, "
              << impacts.size() << " impacts in " << deck.load_steps() << " load steps ("
              << deck.steps() << " steps), running ccx (log: " << (dir / "ccx.log").string()
              << ") ...\n";
    fe = run_calculix(dir, model, impacts, options);
    std::cerr << "peen_to_fem: ccx done in " << fe.wall_seconds << " s: "
              << fe.profile.size() << " depths in " << (dir / "residual_stress.csv").string() << '\n';
  } else {
    std::ofstream out(dir / "peening.inp");
    fe.deck = write_abaqus_input(out, model, impacts, options);
    if (!out) throw config_error("out: cannot write " + (dir / "peening.inp").string());
    std::cerr << "peen_to_fem: wrote " << (dir / "peening.inp").string() << " ("
              << impacts.size() << " impacts in " << fe.deck.load_steps() << " load steps); "
              << (fem.no_ccx ? "--no-ccx" : "ccx not on PATH (Debian: calculix-ccx)")
              << ": no residual_stress.csv\n";
  }

  // 4. The plot.
  bool plotted = false;
  if (fe.completed) {
    const bool gnuplot = gnuplot_available();
    plotted = write_and_run_gnuplot(dir, "residual_stress", plot_script(), gnuplot);
    if (plotted)
      std::cerr << "peen_to_fem: wrote " << (dir / "residual_stress.png").string() << '\n';
    else
      std::cerr << "peen_to_fem: " << (gnuplot ? "gnuplot failed" : "gnuplot not on PATH")
                << ": no PNG (script: " << (dir / "residual_stress.gp").string() << ")\n";
  }

  nlohmann::json j;
  j["shots_emitted"] = dem.shots_emitted;
  j["shot_target_collisions"] = dem.shot_target;
  j["shot_shot_collisions"] = dem.shot_shot;
  j["mean_impact_velocity_m_s"] = dem.mean_speed;
  j["dem_simulated_seconds"] = dem.simulated_seconds;
  j["dem_wall_seconds"] = dem.wall_seconds;
  j["fem_impacts"] = impacts.size();
  j["load_steps"] = fe.deck.load_steps();
  j["separation_m"] = fe.deck.separation_m;
  j["elements"] = model.mesh.elements.size();
  j["ccx_ran"] = fe.ran;
  j["ccx_completed"] = fe.completed;
  j["ccx_wall_seconds"] = fe.wall_seconds;
  j["plot"] = plotted;
  nlohmann::json profile = nlohmann::json::array();
  for (const auto& p : fe.profile) profile.push_back({p.depth_m, p.s11_pa, p.s22_pa});
  j["residual_stress_depth_s11_s22"] = profile;
  j["wall_seconds"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  j["settings"] = settings_json(c, scene);
  j["settings"]["block"] = {{"size_m", fem.block_size},     {"depth_m", fem.block_depth},
                            {"elements_xy", fem.elements_xy}, {"elements_z", fem.elements_z},
                            {"grading", fem.grading},        {"window_m", fem.block_size},
                            {"profile_size_m", 2 * profile_half}};
  {
    std::ofstream summary(dir / "summary.json");
    summary << j.dump(2) << '\n';
  }
  if (c.json) {
    std::cout << j.dump() << '\n';
  } else {
    std::cout << "peen_to_fem: " << dem.shots_emitted << " shots, " << dem.shot_target
              << " impacts, " << impacts.size() << " on the window, " << fe.deck.load_steps()
              << " load steps\n";
    if (fe.completed) {
      std::cout << "depth_mm  S11_MPa  S22_MPa\n";
      for (const auto& p : fe.profile) {
        char line[96];
        std::snprintf(line, sizeof line, "%8.3f %8.1f %8.1f\n", p.depth_m * 1e3, p.s11_pa * 1e-6,
                      p.s22_pa * 1e-6);
        std::cout << line;
      }
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return exit_code_of("peen_to_fem", [&] { return run(argc, argv); });
}
