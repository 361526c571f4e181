// scene_throughput: the paper's scene (100 m/s, 90 and 45 degrees, fixed CoR 0.4, shot-shot
// 0.5, friction 0.3, step 20 % of Rayleigh) for N shots (default 10,000): wall time,
// particle-steps per second, impacts per wall-second, mean shots in flight, and the collision
// statistics, with shot-target contacts sampled by dt (as LIGGGHTS) and resolved from the touch
// (peendem's default), and with multi-rate stepping (32 fine steps per macro step: shots that
// cannot touch anything fly ballistically; shot_peening's default). "in_flight" is shots per
// step; pstep/s counts every shot at every fine step, flown ballistically or not.
//
// Usage: scene_throughput [shots] [repeats] [skin_m]
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "../common/positional.hpp"
#include "peendem/observe/statistics.hpp"
#include "peendem/peendem.hpp"
#include "peendem/scene/paper_scene.hpp"
#include "peendem/scene/simulation.hpp"

using namespace peendem;
using V3 = Eigen::Vector3d;

namespace {

struct Row {
  double cpu = 0, wall = 0, particle_steps = 0, steps = 0;
  std::size_t shot_target = 0, shot_shot = 0, resolved = 0, aborted = 0;
  double mean_speed = 0, mean_normal = 0, energy = 0;
};

Row run(double angle, int resolved_steps, int substeps, std::size_t shots, double skin) {
  PaperScene<double> scene = paper_scene<double>(100.0, angle, shots);
  scene.settings.resolved_steps_per_contact = resolved_steps;
  scene.settings.multi_rate.substeps = substeps;
  Simulation sim(scene.settings, HertzMindlinExact{}, FixedRestitution<double>(0.4),
                 HashedCellList<double>(skin), CircularNozzle<double>(scene.nozzle),
                 CollisionCounter{}, EnergyDissipation<double>{},
                 ImpactSpeedStatistics<double>(100.0));
  const auto start = std::chrono::steady_clock::now();
  const std::clock_t cpu_start = std::clock();
  sim.run({});
  Row r;
  r.cpu = double(std::clock() - cpu_start) / CLOCKS_PER_SEC;  // this process's CPU time
  r.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.particle_steps = double(sim.particle_steps());
  r.steps = double(sim.steps());
  r.shot_target = sim.observer<CollisionCounter>().shot_target;
  r.shot_shot = sim.observer<CollisionCounter>().shot_shot;
  r.resolved = sim.resolved_target_impacts();
  r.aborted = sim.aborted_resolved_contacts();
  r.mean_speed = sim.observer<ImpactSpeedStatistics<double>>().mean_impact_speed();
  r.mean_normal = sim.observer<ImpactSpeedStatistics<double>>().mean_normal_impact_speed();
  r.energy = sim.observer<EnergyDissipation<double>>().shot_target;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const char* usage = "scene_throughput [shots] [repeats] [skin_m]";
  using peendem_bench::positional;
  const auto shots = std::size_t(positional(argc, argv, 1, 10000, 1, 1e8, "shots", usage));
  const int repeats = int(positional(argc, argv, 2, 1, 1, 1000, "repeats", usage));
  // m; default one shot diameter, as shot_peening
  const double skin = positional(argc, argv, 3, 0.58e-3, 0, 0.01, "skin_m", usage);
  std::printf("# paper scene, %zu shots, dt = 0.2 T_R, HashedCellList skin %g m, one core; "
              "CPU time (rates per CPU second) = median of %d runs\n", shots, skin, repeats);
  std::printf("%-6s %-12s %8s %8s %12s %10s %9s %8s %8s %9s %8s %8s %8s\n", "angle", "contacts",
              "cpu_s", "wall_s", "pstep/s", "impacts/s", "in_flight", "s-t", "s-s", "resolved", "v_imp",
              "v_n", "E_st_J");
  (void)run(90.0, 64, 0, 20, skin);  // builds the restitution maps before the clocks start
  for (double angle : {90.0, 45.0})
    for (const auto& [resolved, substeps] : {std::pair{0, 0}, std::pair{64, 0}, std::pair{64, 32}}) {
      std::vector<Row> rows;
      for (int k = 0; k < repeats; ++k) rows.push_back(run(angle, resolved, substeps, shots, skin));
      std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.cpu < b.cpu; });
      const Row& r = rows[rows.size() / 2];
      const std::string stepping =
          std::string(resolved ? "resolved" : "dt") + (substeps ? "+mr" + std::to_string(substeps) : "");
      std::printf("%-6.1f %-12s %8.3f %8.3f %12.4g %10.4g %9.1f %8zu %8zu %9zu %8.3f %8.3f %8.4f\n", angle,
                  stepping.c_str(), r.cpu, r.wall, r.particle_steps / r.cpu,
                  double(r.shot_target) / r.cpu, r.particle_steps / r.steps, r.shot_target,
                  r.shot_shot, r.resolved, r.mean_speed, r.mean_normal, r.energy);
    }
  return 0;
}
