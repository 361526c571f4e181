// policy_cost: what each left-out policy saves, in CPU time per particle-step and in the
// Simulation object's own storage. The paper's scene (scene_throughput: 100 m/s, 90 degrees,
// the 30 mm cube, shot-shot CoR 0.5, friction 0.3, dt = 0.2 T_R) is run with the full policy
// set, then with one policy left out at a time, then with the leanest set:
//
//   full            HertzMindlinExact, ImpactCountTable, HashedCellList, CircularNozzle,
//                   ImpactLog, CollisionCounter, EnergyDissipation, ImpactSpeedStatistics,
//                   ImpactSpeedWindows
//   no_pairs        NoPairs instead of HashedCellList (no shot-shot contacts, no contact map)
//   fixed_cor       FixedRestitution 0.4 instead of the table (no spot counter)
//   no_tangential   HertzExact instead of HertzMindlinExact (no tangential spring history)
//   no_impact_log   the full set without ImpactLog
//   no_observers    the full set without any observer
//   leanest         HertzExact, FixedRestitution 0.4, NoPairs, CircularNozzle, no observers
//
// Leaving out a policy changes the physics of some variants (no_pairs has no shot-shot
// collisions, fixed_cor other rebounds), so runs differ in particle-steps; the cost is
// normalised per particle-step (one particle advanced by one step). CPU time of this process
// (clock_gettime(CLOCK_PROCESS_CPUTIME_ID): the machine is shared), the median of R repeats;
// the variants are interleaved (full, no_pairs, ..., full, no_pairs, ...) so that a change in
// the machine's load hits all of them alike. sizeof is the object itself: what a policy keeps
// on the heap (the log's records, the contact maps' nodes) comes on top for those that have it;
// the per-contact part is shown as the size of one shot-target and one shot-shot episode (the
// tangential spring lives there, so HertzExact shrinks the episodes, not the Simulation).
//
// Usage: policy_cost [shots=2000] [repeats=3] [resolved_steps_per_contact=64] [skin_m=5e-4]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <functional>
#include <string>
#include <vector>

#include "peendem/observe/impact_log.hpp"
#include "peendem/observe/speed_windows.hpp"
#include "peendem/observe/statistics.hpp"
#include "peendem/peendem.hpp"
#include "peendem/scene/paper_scene.hpp"
#include "peendem/scene/simulation.hpp"

using namespace peendem;
using V3 = Eigen::Vector3d;

namespace {

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

struct Run {
  double cpu_s = 0, particle_steps = 0, steps = 0;
  std::size_t target_impacts = 0, pair_rebuilds = 0;
};

struct Variant {
  std::string name;
  std::size_t simulation_bytes = 0;  // sizeof(Simulation<...>)
  std::size_t target_episode_bytes = 0, pair_episode_bytes = 0;  // per open contact
  std::function<Run()> run;
  std::vector<Run> runs;
};

struct Scene {
  SceneSettings<double> settings;
  CircularNozzleParameters<double> nozzle;
  double skin = 5e-4;
};

/// The scene of benchmarks/scene_throughput at 90 degrees (scene/paper_scene.hpp).
Scene policy_scene(std::size_t shots, int resolved_steps, double skin) {
  const PaperScene<double> paper = paper_scene<double>(100.0, 90.0, shots);
  Scene s{paper.settings, paper.nozzle, skin};
  s.settings.resolved_steps_per_contact = resolved_steps;
  return s;
}

/// A variant from a factory of its Simulation (a prvalue: no copy, no move).
template <class Make>
Variant variant(std::string name, Make make) {
  using Sim = decltype(make());
  Variant v;
  v.name = std::move(name);
  v.simulation_bytes = sizeof(Sim);
  v.target_episode_bytes = sizeof(typename Sim::TargetEpisode);
  v.pair_episode_bytes = Sim::has_shot_shot ? sizeof(typename Sim::PairEpisode) : 0;
  v.run = [make] {
    Sim sim = make();
    const double start = cpu_seconds();
    sim.run({});
    Run r;
    r.cpu_s = cpu_seconds() - start;
    r.particle_steps = double(sim.particle_steps());
    r.steps = double(sim.steps());
    r.target_impacts = sim.target_impacts();
    r.pair_rebuilds = sim.pair_source().rebuild_count();
    return r;
  };
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  const std::size_t shots = argc > 1 ? std::size_t(std::atol(argv[1])) : 2000;
  const int repeats = argc > 2 ? std::max(1, std::atoi(argv[2])) : 3;
  const int resolved = argc > 3 ? std::atoi(argv[3]) : 64;
  const double skin = argc > 4 ? std::atof(argv[4]) : 5e-4;
  const Scene scene = policy_scene(shots, resolved, skin);
  const double v_i = scene.nozzle.speed;

  using Table = ImpactCountTable<double>;
  using Fixed = FixedRestitution<double>;
  using Cells = HashedCellList<double>;
  using Nozzle = CircularNozzle<double>;
  const auto& s = scene.settings;
  const auto& p = scene.nozzle;
  std::vector<Variant> variants;
  variants.push_back(variant("full", [=] {
    return Simulation(s, HertzMindlinExact{}, Table{}, Cells(skin), Nozzle(p), ImpactLog<double>{},
                      CollisionCounter{}, EnergyDissipation<double>{},
                      ImpactSpeedStatistics<double>(v_i), ImpactSpeedWindows<double>(v_i));
  }));
  variants.push_back(variant("no_pairs", [=] {
    return Simulation(s, HertzMindlinExact{}, Table{}, NoPairs{}, Nozzle(p), ImpactLog<double>{},
                      CollisionCounter{}, EnergyDissipation<double>{},
                      ImpactSpeedStatistics<double>(v_i), ImpactSpeedWindows<double>(v_i));
  }));
  variants.push_back(variant("fixed_cor", [=] {
    return Simulation(s, HertzMindlinExact{}, Fixed(0.4), Cells(skin), Nozzle(p),
                      ImpactLog<double>{}, CollisionCounter{}, EnergyDissipation<double>{},
                      ImpactSpeedStatistics<double>(v_i), ImpactSpeedWindows<double>(v_i));
  }));
  variants.push_back(variant("no_tangential", [=] {
    return Simulation(s, HertzExact{}, Table{}, Cells(skin), Nozzle(p), ImpactLog<double>{},
                      CollisionCounter{}, EnergyDissipation<double>{},
                      ImpactSpeedStatistics<double>(v_i), ImpactSpeedWindows<double>(v_i));
  }));
  variants.push_back(variant("no_impact_log", [=] {
    return Simulation(s, HertzMindlinExact{}, Table{}, Cells(skin), Nozzle(p), CollisionCounter{},
                      EnergyDissipation<double>{}, ImpactSpeedStatistics<double>(v_i),
                      ImpactSpeedWindows<double>(v_i));
  }));
  variants.push_back(variant("no_observers", [=] {
    return Simulation(s, HertzMindlinExact{}, Table{}, Cells(skin), Nozzle(p));
  }));
  variants.push_back(variant("leanest", [=] {
    return Simulation(s, HertzExact{}, Fixed(0.4), NoPairs{}, Nozzle(p));
  }));

  // Warm-up: the first resolved contact of a process builds the restitution map (~10 ms).
  {
    Scene warm = policy_scene(50, resolved, skin);
    Simulation sim(warm.settings, HertzMindlinExact{}, Table{}, Cells(skin), Nozzle(warm.nozzle));
    sim.run({});
  }
  for (int k = 0; k < repeats; ++k)
    for (auto& v : variants) v.runs.push_back(v.run());

  std::printf("# policy_cost: paper scene at 90 deg, %zu shots, dt = 0.2 T_R, the 30 mm cube, "
              "resolved_steps_per_contact %d, skin %g m; CPU ns per particle-step = median of %d "
              "interleaved runs (CPU time of this process)\n",
              shots, resolved, skin, repeats);
  std::printf("%-14s %9s %9s %9s %9s %8s %9s %9s %8s %9s %10s %9s\n", "variant", "ns/pstep",
              "min", "max", "saving", "cpu_s", "psteps", "in_flight", "s-t", "sizeof_B",
              "s-t_epi_B", "s-s_epi_B");
  double full_ns = 0;
  for (auto& v : variants) {
    std::vector<double> ns;
    for (const Run& r : v.runs) ns.push_back(1e9 * r.cpu_s / r.particle_steps);
    std::vector<double> sorted = ns;
    std::sort(sorted.begin(), sorted.end());
    const double median = sorted[sorted.size() / 2];
    if (v.name == "full") full_ns = median;
    // The run whose ns/pstep is the median, for the other columns.
    const Run& r = v.runs[std::size_t(std::find(ns.begin(), ns.end(), median) - ns.begin())];
    std::printf("%-14s %9.2f %9.2f %9.2f %8.1f%% %8.3f %9.4g %9.1f %8zu %9zu %10zu %9zu\n",
                v.name.c_str(), median, sorted.front(), sorted.back(),
                100.0 * (1.0 - median / full_ns), r.cpu_s, r.particle_steps,
                r.particle_steps / r.steps, r.target_impacts, v.simulation_bytes,
                v.target_episode_bytes, v.pair_episode_bytes);
  }
  return 0;
}
