// multi_rate_error: error against run time of multi-rate stepping on the paper's scene (100 m/s,
// fixed CoR 0.4, shot-shot 0.5, friction 0.3, 30 mm cube, resolved shot-target contacts), against
// a fixed fine step (5 % of the Rayleigh step) as the reference: mean impact velocity, mean
// normal impact velocity, shot-target and shot-shot collisions, energy lost in shot-target
// contacts, each the mean over seeds, as a difference from the reference's mean; the seed-to-
// seed scatter of the reference (standard error of its mean) says how much of a difference is
// sampling noise. The last rows resolve each shot-target contact in fewer steps than the
// default 64 (SceneSettings::resolved_steps_per_contact). CPU seconds per run (this process's
// CPU time, median over the seeds; the machine may be shared); the restitution maps are built
// before the clock starts.
//
// Usage: multi_rate_error [shots=10000] [seeds=4] [angle_deg=90]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

#include "../common/positional.hpp"
#include "peendem/observe/statistics.hpp"
#include "peendem/peendem.hpp"
#include "peendem/scene/paper_scene.hpp"
#include "peendem/scene/simulation.hpp"

using namespace peendem;

namespace {

constexpr int figure_count = 5;
const char* const figure_names[figure_count] = {"v_imp", "v_n", "s-t", "s-s", "E_st"};

struct Run {
  double cpu = 0, fine_fraction = 0;
  double figures[figure_count] = {};
};

Run run(double dt_fraction, int substeps, std::uint64_t seed, std::size_t shots, double angle,
        bool jumps = true, int resolved_steps = 64) {
  PaperScene<double> scene = paper_scene<double>(100.0, angle, shots, dt_fraction);
  scene.nozzle.seed = seed;
  scene.settings.multi_rate.substeps = substeps;
  scene.settings.multi_rate.ballistic_jumps = jumps;
  scene.settings.resolved_steps_per_contact = resolved_steps;
  Simulation sim(scene.settings, HertzMindlinExact{}, FixedRestitution<double>(0.4),
                 HashedCellList<double>(0.25 * scene.nozzle.shot_radius),
                 CircularNozzle<double>(scene.nozzle), CollisionCounter{},
                 EnergyDissipation<double>{}, ImpactSpeedStatistics<double>(100.0));
  const std::clock_t start = std::clock();
  sim.run({});
  Run r;
  r.cpu = double(std::clock() - start) / CLOCKS_PER_SEC;
  r.fine_fraction = double(sim.fine_particle_steps()) / double(sim.particle_steps());
  const auto& speeds = sim.observer<ImpactSpeedStatistics<double>>();
  r.figures[0] = speeds.mean_impact_speed();
  r.figures[1] = speeds.mean_normal_impact_speed();
  r.figures[2] = double(sim.observer<CollisionCounter>().shot_target);
  r.figures[3] = double(sim.observer<CollisionCounter>().shot_shot);
  r.figures[4] = sim.observer<EnergyDissipation<double>>().shot_target;
  return r;
}

struct Config {
  std::string name;
  double dt_fraction;
  int substeps;
  bool jumps = true;  ///< MultiRate::ballistic_jumps
  int resolved_steps = 64;  ///< SceneSettings::resolved_steps_per_contact
};

}  // namespace

int main(int argc, char** argv) {
  const char* usage = "multi_rate_error [shots=10000] [seeds=4] [angle_deg=90]";
  using peendem_bench::positional;
  const auto shots = std::size_t(positional(argc, argv, 1, 10000, 1, 1e8, "shots", usage));
  const int seeds = int(positional(argc, argv, 2, 4, 1, 1000, "seeds", usage));
  const double angle = positional(argc, argv, 3, 90, 1, 90, "angle_deg", usage);
  for (const int steps : {64, 32, 16})  // builds the restitution maps outside the clock
    (void)run(0.2, 0, 99, 20, angle, true, steps);
  const std::vector<Config> configs = {
      {"fixed 0.05 T_R (reference)", 0.05, 0}, {"fixed 0.2 T_R", 0.2, 0},
      {"multi-rate 0.2 T_R x 8", 0.2, 8},      {"multi-rate 0.2 T_R x 16", 0.2, 16},
      {"multi-rate 0.2 T_R x 32", 0.2, 32},    {"multi-rate 0.2 T_R x 64", 0.2, 64},
      {"multi-rate 0.1 T_R x 32", 0.1, 32},    {"x 32, no ballistic jumps", 0.2, 32, false},
      {"x 64, no ballistic jumps", 0.2, 64, false},
      {"x 32, resolved in 32 steps", 0.2, 32, true, 32},
      {"x 32, resolved in 16 steps", 0.2, 32, true, 16}};
  std::printf("# paper scene, %zu shots, %.1f deg, %d seeds; figures: mean over seeds; "
              "differences from the reference in %%\n", shots, angle, seeds);
  std::printf("%-28s %8s %7s", "stepping", "cpu_s", "fine%");
  for (const char* f : figure_names) std::printf(" %10s %7s", f, "d%");
  std::printf("\n");
  double reference[figure_count] = {};
  for (std::size_t k = 0; k < configs.size(); ++k) {
    const Config& c = configs[k];
    std::vector<Run> runs;
    for (int s = 0; s < seeds; ++s)
      runs.push_back(
          run(c.dt_fraction, c.substeps, 1 + s, shots, angle, c.jumps, c.resolved_steps));
    std::vector<double> cpu;
    double mean[figure_count] = {}, fine = 0;
    for (const Run& r : runs) {
      cpu.push_back(r.cpu);
      fine += r.fine_fraction / seeds;
      for (int f = 0; f < figure_count; ++f) mean[f] += r.figures[f] / seeds;
    }
    std::sort(cpu.begin(), cpu.end());
    if (k == 0) std::copy(mean, mean + figure_count, reference);
    std::printf("%-28s %8.3f %7.2f", c.name.c_str(), cpu[cpu.size() / 2], 100 * fine);
    for (int f = 0; f < figure_count; ++f)
      std::printf(" %10.4f %+7.2f", mean[f], 100 * (mean[f] / reference[f] - 1));
    std::printf("\n");
    if (k == 0 && seeds > 1) {  // the seed scatter: standard error of the reference's mean
      std::printf("%-28s %8s %7s", "  (its std. error of mean)", "", "");
      for (int f = 0; f < figure_count; ++f) {
        double var = 0;
        for (const Run& r : runs) var += (r.figures[f] - mean[f]) * (r.figures[f] - mean[f]);
        const double se = std::sqrt(var / (seeds - 1) / seeds);
        std::printf(" %10.4f %7.2f", se, 100 * se / mean[f]);
      }
      std::printf("\n");
    }
    std::fflush(stdout);
  }
  return 0;
}
