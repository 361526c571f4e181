// soak: the paper's scene (100 m/s, 90 degrees, fixed CoR 0.4, shot-shot 0.5, friction 0.3,
// step 20 % of Rayleigh, the 30 mm cube, resolved shot-target contacts; built as
// benchmarks/scene_throughput) for N shots (default 100,000), with the impact log streamed to a
// temporary file (observe/impact_csv_stream.hpp). Reports
//   - the kinetic-energy balance: |KE - ledger| / emitted, worst over the run (every 1000
//     steps) and at the end, and the closure emitted - removed + contact work at the end;
//   - memory: VmHWM and VmRSS (/proc/self/status) after 10 % of the shots and at the end;
//   - throughput (shots emitted per CPU second, impacts and particle-steps per CPU second) over
//     the first and the last 10 % of the emitted shots;
//   - the stability guard's cost: its CPU time per call on the scene at half the run (timed
//     apart: 20,000 calls), the same N-shot run again with DefaultStabilityGuard (CPU time of
//     both), and `ab_repeats` alternating runs of `ab_shots` shots without / with the guard
//     (median CPU time ratio).
//
// Usage: soak [shots=100000] [ab_repeats=3] [ab_shots=10000]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>
#include <vector>

#include "peendem/observe/impact_csv_stream.hpp"
#include "peendem/observe/stability_guard.hpp"
#include "peendem/observe/statistics.hpp"
#include "peendem/peendem.hpp"
#include "peendem/scene/paper_scene.hpp"
#include "peendem/scene/simulation.hpp"

using namespace peendem;
using V3 = Eigen::Vector3d;

namespace {

double cpu_seconds() { return double(std::clock()) / CLOCKS_PER_SEC; }

/// A field of /proc/self/status in kB (VmHWM: the resident high-water mark), or -1.
long status_kb(const char* field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const std::string key = std::string(field) + ":";
  while (std::getline(in, line))
    if (line.rfind(key, 0) == 0) return std::atol(line.c_str() + key.size());
  return -1;
}

/// CPU time of one guard call (ns) on the scene as it is: `calls` calls timed together.
template <class Guard, class Sim>
double guard_ns_per_call(const Guard& guard, const Sim& sim, int calls) {
  const double start = cpu_seconds();
  for (int k = 0; k < calls; ++k) guard.on_step(sim);
  return 1e9 * (cpu_seconds() - start) / calls;
}

struct NoGuard {};

struct Window {
  double cpu = 0, particle_steps = 0;
  std::size_t shots = 0, impacts = 0, steps = 0;
};

struct Report {
  double cpu = 0, wall = 0;
  double per_step_guards_ns = 0, energy_guard_ns = 0, in_flight_at_half = 0;
  double worst_balance = 0, end_balance = 0, closure = 0;
  long hwm_10 = 0, rss_10 = 0, hwm_end = 0, rss_end = 0;
  Window first, last;
  std::size_t impacts = 0, shot_shot = 0, steps = 0, csv_rows = 0;
  double mean_speed = 0;
};

template <class Guard>
Report run(std::size_t shots, Guard guard, const std::filesystem::path& csv, bool measure) {
  const PaperScene<double> scene = paper_scene<double>(100.0, 90.0, shots);
  Report r;
  Simulation sim(scene.settings, HertzMindlinExact{}, FixedRestitution<double>(0.4),
                 HashedCellList<double>(0.5e-3), CircularNozzle<double>(scene.nozzle),
                 CollisionCounter{}, ImpactSpeedStatistics<double>(100.0),
                 ImpactCsvStream<double>(csv, 256), guard);
  const std::size_t tenth = std::max<std::size_t>(1, shots / 10);
  const double cpu0 = cpu_seconds();
  const auto wall0 = std::chrono::steady_clock::now();
  Window at10, at90, at100;
  bool seen10 = false, seen50 = false, seen90 = false, seen100 = false;
  const auto mark = [&](const auto& s) {
    Window w;
    w.cpu = cpu_seconds() - cpu0;
    w.particle_steps = double(s.particle_steps());
    w.shots = s.shots_emitted();
    w.impacts = s.target_impacts();
    w.steps = s.steps();
    return w;
  };
  sim.run({}, [&](const auto& s) {
    if (measure && s.steps() % 1000 == 0) {
      const auto& l = s.energy();
      if (l.emitted > 0)
        r.worst_balance = std::max(
            r.worst_balance, std::abs(s.kinetic_energy() - l.expected_kinetic_energy()) / l.emitted);
    }
    const std::size_t n = s.shots_emitted();
    if (!seen10 && n >= tenth) {
      seen10 = true, at10 = mark(s);
      r.hwm_10 = status_kb("VmHWM"), r.rss_10 = status_kb("VmRSS");
    }
    if (measure && !seen50 && n >= shots / 2) {
      // The guard's cost on the scene at half the run, timed apart from it: the three checks
      // that run every step, and the energy check (which runs every 64th step) on its own.
      seen50 = true;
      r.in_flight_at_half = double(s.particles().size());
      r.per_step_guards_ns = guard_ns_per_call(
          StabilityGuard<FiniteStateGuard<double>, OverlapGuard<double>, TunnellingGuard<double>>{},
          s, 20000);
      r.energy_guard_ns = guard_ns_per_call(EnergyGrowthGuard<double>(1e-2, 1), s, 20000);
    }
    if (!seen90 && n >= shots - tenth) seen90 = true, at90 = mark(s);
    if (!seen100 && n >= shots) seen100 = true, at100 = mark(s);
  });
  r.cpu = cpu_seconds() - cpu0;
  r.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  r.hwm_end = status_kb("VmHWM"), r.rss_end = status_kb("VmRSS");
  const auto& l = sim.energy();
  r.end_balance = std::abs(sim.kinetic_energy() - l.expected_kinetic_energy()) / l.emitted;
  r.closure = std::abs(l.emitted - l.removed + l.gravity_work + l.shot_target_work +
                       l.shot_shot_work - sim.kinetic_energy()) / l.emitted;
  r.first = at10;
  r.last.cpu = at100.cpu - at90.cpu;
  r.last.particle_steps = at100.particle_steps - at90.particle_steps;
  r.last.shots = at100.shots - at90.shots;
  r.last.impacts = at100.impacts - at90.impacts;
  r.last.steps = at100.steps - at90.steps;
  r.impacts = sim.target_impacts();
  r.shot_shot = sim.template observer<CollisionCounter>().shot_shot;
  r.steps = sim.steps();
  r.mean_speed = sim.template observer<ImpactSpeedStatistics<double>>().mean_impact_speed();
  auto& stream = sim.template observer<ImpactCsvStream<double>>();
  stream.flush();
  r.csv_rows = stream.rows_flushed();
  return r;
}

void print_window(const char* name, const Window& w) {
  std::printf("  %-10s %8zu shots %9zu impacts %9zu steps %8.2f cpu_s  %8.0f shots/cpu_s "
              "%8.0f impacts/cpu_s %10.4g pstep/cpu_s\n",
              name, w.shots, w.impacts, w.steps, w.cpu, w.shots / w.cpu, w.impacts / w.cpu,
              w.particle_steps / w.cpu);
}

}  // namespace

int main(int argc, char** argv) {
  const std::size_t shots = argc > 1 ? std::size_t(std::atol(argv[1])) : 100000;
  const int ab_repeats = argc > 2 ? std::atoi(argv[2]) : 3;
  const std::size_t ab_shots = argc > 3 ? std::size_t(std::atol(argv[3])) : 10000;
  const auto csv = std::filesystem::temp_directory_path() /
                   ("peendem_soak_" + std::to_string(::getpid()) + ".csv");
  std::printf("# soak: paper scene (100 m/s, 90 deg, CoR 0.4, shot-shot 0.5, mu 0.3, dt = 0.2 T_R, "
              "30 mm cube, resolved contacts, HashedCellList skin 0.5 mm), %zu shots, impact log "
              "streamed to %s; one core\n", shots, csv.c_str());
  std::printf("# VmHWM before the run: %ld kB\n", status_kb("VmHWM"));

  const Report a = run(shots, NoGuard{}, csv, true);
  const double csv_bytes = double(std::filesystem::file_size(csv));
  std::printf("without guard: %.2f cpu_s, %.2f wall_s, %zu steps, %zu shot-target, %zu shot-shot, "
              "mean impact speed %.3f m/s, %zu csv rows (%.1f MB)\n",
              a.cpu, a.wall, a.steps, a.impacts, a.shot_shot, a.mean_speed, a.csv_rows, csv_bytes / 1e6);
  std::printf("  energy balance |KE - ledger| / emitted: worst %.3g (every 1000 steps), end %.3g; "
              "closure |emitted - removed + work - KE| / emitted at the end %.3g\n",
              a.worst_balance, a.end_balance, a.closure);
  std::printf("  memory: VmHWM %ld kB, VmRSS %ld kB after 10 %% of the shots; VmHWM %ld kB, "
              "VmRSS %ld kB at the end\n", a.hwm_10, a.rss_10, a.hwm_end, a.rss_end);
  print_window("first 10%", a.first);
  print_window("last 10%", a.last);
  std::printf("  throughput last / first 10 %%: %.3f (shots per cpu s)\n",
              (a.last.shots / a.last.cpu) / (a.first.shots / a.first.cpu));

  const double step_ns = 1e9 * a.cpu / double(a.steps);
  std::printf("guard cost at half the run (%.0f shots in flight; a step costs %.0f ns of CPU on "
              "average): finite + overlap + tunnelling %.1f ns per step (%.2f %%), energy check "
              "%.1f ns per call = %.1f ns per step at every 64 steps; together %.2f %% of a step\n",
              a.in_flight_at_half, step_ns, a.per_step_guards_ns, 100 * a.per_step_guards_ns / step_ns,
              a.energy_guard_ns, a.energy_guard_ns / 64,
              100 * (a.per_step_guards_ns + a.energy_guard_ns / 64) / step_ns);
  const Report b = run(shots, DefaultStabilityGuard<double>{}, csv, false);
  std::printf("with DefaultStabilityGuard: %.2f cpu_s (%+.2f %% against without), %zu shot-target "
              "(%s)\n",
              b.cpu, 100 * (b.cpu / a.cpu - 1), b.impacts, b.impacts == a.impacts ? "same" : "DIFFERENT");

  if (ab_repeats > 0) {
    std::vector<double> ratios;
    std::printf("A/B, %zu shots, without / with guard, cpu_s:", ab_shots);
    for (int k = 0; k < ab_repeats; ++k) {
      const double without = run(ab_shots, NoGuard{}, csv, false).cpu;
      const double with = run(ab_shots, DefaultStabilityGuard<double>{}, csv, false).cpu;
      std::printf(" %.3f/%.3f", without, with);
      ratios.push_back(with / without);
    }
    std::sort(ratios.begin(), ratios.end());
    std::printf("; median with/without %.4f\n", ratios[ratios.size() / 2]);
  }
  std::filesystem::remove(csv);
  return 0;
}
