// scaling: does the cost per particle-step stay flat as the scene grows (issue 7)?
//
// (a) Mass flow. The paper's scene (100 m/s, 90 degrees, the 30 mm cube, fixed CoR 0.4,
//     shot-shot 0.5, friction 0.3, dt = 0.2 T_R, HashedCellList) with the nozzle's mass flow
//     rate times 1, 10 and 100 (9.25, 92.5, 925 kg/min), each for the same simulated time, with
//     shot-target contacts resolved from the touch (the scene's default, 64 steps per contact)
//     and sampled by dt (0). Reported: shots emitted and the nozzle's deferred placements (at
//     x100 the jet is dense enough that the exit disc is sometimes full) and the emitted shots the
//     scene held at the nozzle because a shot was in their place, mean and peak shots in
//     flight, CPU ns per particle-step, cell-list rebuilds per step and candidate pairs per
//     particle at the last build, and the collision counts.
// (b) Dense bed. N shots of the paper's size on a face-centred cubic lattice at contact
//     distance (nearest neighbours 2R apart), each site moved uniformly within a ball of
//     0.004 R, so about half the nearest neighbours overlap by up to ~2 um; the lowest layer
//     0.005 R into the plane z = 0; velocities uniform in a ball of 0.05 m/s; gravity. It is a
//     jittered lattice, not a random close packing: the overlaps push the shots apart, so
//     contacts open and close all the time (a dense granular gas, not a bed at rest). Shots
//     are added to particles() before the first step (an emitter's shots that overlap are held
//     back by the scene) and stepped a fixed number of steps through the same Simulation
//     (HertzMindlinExact, FixedRestitution 0.4, HashedCellList). Reported: CPU ns per
//     particle-step and per contact-step (one open contact advanced one step), candidate pairs
//     per particle at the last build, touching pairs per particle (mean over the steps),
//     shot-shot contact episodes that ended. N = 1e3 .. 1e5.
//
// CPU time of this process (clock_gettime(CLOCK_PROCESS_CPUTIME_ID)), median of --repeats runs.
//
// Usage: scaling [--time-ms 1] [--factors 1,10,100] [--bed 1000,10000,100000]
//                [--bed-steps 200] [--repeats 1] [--skin 5e-4]
//                [--bed-skin 5e-5]
//                [--contacts resolved,dt,mr16] [--threads 1]
//   --contacts: resolved = shot-target contacts resolved from the touch (64 steps per contact),
//   dt = sampled by the step, mrN = resolved plus multi-rate stepping with N fine steps per
//   macro step (SceneSettings::multi_rate).
//   --factors ''  or  --bed ''  skips that part.
//   --threads N: SceneSettings::threads for every run (N > 1 needs a build with OpenMP). The
//   tables then add wall seconds, and every row ends with a hash of the final state (every
//   shot's id, position and velocity, bit for bit), which must not depend on N.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <exception>
#include <random>
#include <sstream>
#include <string>
#include <vector>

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
double wall_seconds() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

int threads = 1;  ///< --threads: SceneSettings::threads of every run

/// FNV-1a over every shot's id and the bits of its position and velocity, in store order:
/// the particle store, then (with multi-rate stepping) the free shots' ballistic store.
template <class Sim>
std::uint64_t state_hash(const Sim& sim) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  const auto mix = [&](const void* data, std::size_t bytes) {
    const auto* b = static_cast<const unsigned char*>(data);
    for (std::size_t k = 0; k < bytes; ++k) h = (h ^ b[k]) * 0x100000001b3ULL;
  };
  for (const auto* store : {&sim.particles(), &sim.ballistic_particles()})
    for (std::size_t i = 0; i < store->size(); ++i) {
      const auto id = store->id(i);
      mix(&id, sizeof id);
      for (int c = 0; c < 3; ++c) {
        const double x = store->position[i][c], v = store->velocity[i][c];
        mix(&x, sizeof x);
        mix(&v, sizeof v);
      }
    }
  return h;
}

std::vector<double> parse_list(const std::string& text) {
  std::vector<double> values;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) values.push_back(std::atof(item.c_str()));
  return values;
}

/// How shot-target contacts and free flight are stepped.
struct Mode {
  int resolved_steps = 64;  ///< SceneSettings::resolved_steps_per_contact (0 = sampled by dt)
  int substeps = 0;         ///< multi-rate fine steps per macro step (0 = off)
  [[nodiscard]] std::string label() const {
    if (substeps) return "mr" + std::to_string(substeps);
    return resolved_steps ? "resolved" : "dt";
  }
};

template <class T>
void apply_mode(SceneSettings<T>& s, const Mode& mode) {
  s.resolved_steps_per_contact = mode.resolved_steps;
  s.multi_rate.substeps = mode.substeps;
  s.threads = threads;
}

struct Measure {
  double cpu_s = 0, wall_s = 0, particle_steps = 0, steps = 0, peak_in_flight = 0, rebuilds = 0;
  double pairs_per_particle = 0, touching_pairs = 0, plane_contacts = 0, fine_particle_steps = 0;
  std::size_t emitted = 0, deferred = 0, waited = 0, shot_target = 0, shot_shot = 0;
  std::uint64_t hash = 0;
  [[nodiscard]] double ns_per_particle_step() const { return 1e9 * cpu_s / particle_steps; }
};

Measure median(std::vector<Measure> runs) {
  std::sort(runs.begin(), runs.end(), [](const Measure& a, const Measure& b) {
    return a.ns_per_particle_step() < b.ns_per_particle_step();
  });
  return runs[runs.size() / 2];
}

constexpr double shot_radius = 0.29e-3;
constexpr double shot_density = 7800;

SceneSettings<double> base_settings(const Mode& mode) {
  SceneSettings<double> s;
  apply_mode(s, mode);
  s.time_step = 0.2 * rayleigh_time_step(shot_radius, Material<double>::steel());
  s.shot_target_friction = s.shot_shot_friction = 0.3;
  s.shot_shot_restitution = 0.5;
  return s;
}

// ---- (a) mass flow ---------------------------------------------------------------------------

Measure run_flow(double factor, const Mode& mode, double simulated_s, double skin) {
  PaperScene<double> scene = paper_scene<double>(100.0, 90.0, SceneSettings<double>{}.shot_limit);
  CircularNozzleParameters<double>& nozzle = scene.nozzle;
  nozzle.mass_flow_rate *= factor;
  SceneSettings<double>& s = scene.settings;
  apply_mode(s, mode);
  Simulation sim(s, HertzMindlinExact{}, FixedRestitution<double>(0.4),
                 HashedCellList<double>(skin), CircularNozzle<double>(nozzle), CollisionCounter{});
  StopConditions<double> stop;
  stop.simulated_time = simulated_s;
  std::size_t peak = 0;
  double contacts_sampled = 0, shots_sampled = 0;
  const double start = cpu_seconds(), wall_start = wall_seconds();
  sim.run(stop, [&](const auto& m) {
    const std::size_t present = m.shots_in_flight();
    peak = std::max(peak, present);
    contacts_sampled += double(m.open_shot_contacts() + m.open_target_contacts());
    shots_sampled += double(present);
  });
  Measure r;
  r.cpu_s = cpu_seconds() - start;
  r.wall_s = wall_seconds() - wall_start;
  r.hash = state_hash(sim);
  r.particle_steps = double(sim.particle_steps());
  r.fine_particle_steps = double(sim.fine_particle_steps());
  r.steps = double(sim.steps());
  r.peak_in_flight = double(peak);
  r.rebuilds = double(sim.pair_source().rebuild_count());
  const auto& build = sim.pair_source().last_build();
  r.pairs_per_particle =
      build.particle_count ? double(build.pair_count) / double(build.particle_count) : 0;
  r.touching_pairs = contacts_sampled / shots_sampled;  // open contacts per shot
  r.emitted = sim.shots_emitted();
  r.deferred = sim.emitter().deferred_placements();
  r.waited = sim.deferred_emissions();
  r.shot_target = sim.observer<CollisionCounter>().shot_target;
  r.shot_shot = sim.observer<CollisionCounter>().shot_shot;
  return r;
}

// ---- (b) dense bed ---------------------------------------------------------------------------

std::vector<ParticleInit<double>> dense_bed(std::size_t n, unsigned seed, V3& lower, V3& upper) {
  const double a = 2 * shot_radius, cube = a * std::sqrt(2.0);  // FCC cube edge for NN distance a
  const double jitter = 0.004 * shot_radius, press = 0.005 * shot_radius, speed = 0.05;
  const double mass = sphere_mass(shot_radius, shot_density);
  std::size_t cells = 1;  // a block of cells x cells cubes, filled bottom-up
  while (4 * cells * cells * cells < n) ++cells;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  const auto in_ball = [&](double radius) {
    V3 d;
    do d = V3(u(rng), u(rng), u(rng));
    while (d.squaredNorm() > 1);
    return V3(radius * d);
  };
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  std::vector<ParticleInit<double>> shots;
  shots.reserve(n);
  lower = V3::Constant(1e300), upper = V3::Constant(-1e300);
  for (std::size_t iz = 0; shots.size() < n; ++iz)
    for (std::size_t iy = 0; iy < cells && shots.size() < n; ++iy)
      for (std::size_t ix = 0; ix < cells && shots.size() < n; ++ix)
        for (int b = 0; b < 4 && shots.size() < n; ++b) {
          ParticleInit<double> s;
          s.position =
              V3(cube * (double(ix) + basis[b][0]), cube * (double(iy) + basis[b][1]),
                 shot_radius - press + cube * (double(iz) + basis[b][2])) +
              in_ball(jitter);
          s.velocity = in_ball(speed);
          s.radius = shot_radius;
          s.mass = mass;
          lower = lower.cwiseMin(s.position);
          upper = upper.cwiseMax(s.position);
          shots.push_back(s);
        }
  return shots;
}

Measure run_bed(std::size_t n, const Mode& mode, std::uint64_t steps, double skin) {
  V3 lower, upper;
  auto shots = dense_bed(n, 7, lower, upper);
  auto s = base_settings(mode);
  s.gravity = V3(0, 0, -9.81);
  s.domain_lower = lower - V3::Constant(5e-3);
  s.domain_lower.z() = -5e-3;
  s.domain_upper = upper + V3::Constant(5e-3);
  // Straight into the store: the scene would hold back an emitted shot that overlaps another.
  Simulation sim(s, HertzMindlinExact{}, FixedRestitution<double>(0.4),
                 HashedCellList<double>(skin), ShotList<double>({}), CollisionCounter{});
  for (const auto& shot : shots) sim.particles().add(shot);
  StopConditions<double> stop;
  // run() counts macro steps
  stop.steps = mode.substeps ? std::max<std::uint64_t>(1, steps / mode.substeps) : steps;
  double contacts_sampled = 0, shots_sampled = 0;
  const double start = cpu_seconds(), wall_start = wall_seconds();
  sim.run(stop, [&](const auto& m) {
    contacts_sampled += double(m.open_shot_contacts());
    shots_sampled += double(m.shots_in_flight());
  });
  Measure r;
  r.cpu_s = cpu_seconds() - start;
  r.wall_s = wall_seconds() - wall_start;
  r.hash = state_hash(sim);
  r.particle_steps = double(sim.particle_steps());
  r.fine_particle_steps = double(sim.fine_particle_steps());
  r.steps = double(sim.steps());
  r.peak_in_flight = double(sim.shots_in_flight());
  r.rebuilds = double(sim.pair_source().rebuild_count());
  const auto& build = sim.pair_source().last_build();
  r.pairs_per_particle = double(build.pair_count) / double(build.particle_count);
  r.touching_pairs = contacts_sampled / shots_sampled;
  r.plane_contacts = double(sim.open_target_contacts());
  r.emitted = sim.shots_emitted();
  r.shot_target = sim.observer<CollisionCounter>().shot_target;
  r.shot_shot = sim.observer<CollisionCounter>().shot_shot;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  double time_ms = 1, skin = 5e-4, bed_skin = 5e-5;
  std::string factors_text = "1,10,100", bed_text = "1000,10000,100000";
  std::string contacts = "resolved,dt,mr16";
  std::uint64_t bed_steps = 200;
  int repeats = 1;
  for (int k = 1; k + 1 < argc; k += 2) {
    const std::string key = argv[k], value = argv[k + 1];
    if (key == "--time-ms") time_ms = std::atof(value.c_str());
    else if (key == "--factors") factors_text = value;
    else if (key == "--bed") bed_text = value;
    else if (key == "--bed-steps") bed_steps = std::uint64_t(std::atoll(value.c_str()));
    else if (key == "--repeats") repeats = std::max(1, std::atoi(value.c_str()));
    else if (key == "--skin") skin = std::atof(value.c_str());
    else if (key == "--bed-skin") bed_skin = std::atof(value.c_str());
    else if (key == "--contacts") contacts = value;
    else if (key == "--threads") threads = std::atoi(value.c_str());
    else {
      std::fprintf(stderr, "scaling: unknown flag %s\n", key.c_str());
      return 2;
    }
  }
  // resolved | dt | mrN (multi-rate, N fine steps per macro step, resolved contacts)
  std::vector<Mode> modes;
  for (const std::string& item : [&] {
         std::vector<std::string> items;
         std::stringstream in(contacts);
         for (std::string t; std::getline(in, t, ',');) items.push_back(t);
         return items;
       }()) {
    if (item == "resolved") modes.push_back({64, 0});
    else if (item == "dt") modes.push_back({0, 0});
    else if (item.rfind("mr", 0) == 0) modes.push_back({64, std::atoi(item.c_str() + 2)});
    else {
      std::fprintf(stderr, "scaling: unknown --contacts item %s\n", item.c_str());
      return 2;
    }
  }

  // Warm-up: the first contact of a process builds the restitution map (~0.1 s).
  run_flow(1, Mode{}, 0.3e-3, skin);

  const auto factors = parse_list(factors_text);
  if (!factors.empty()) {
    std::printf("# (a) paper scene at 90 deg, mass flow x factor, %g ms simulated, dt = 0.2 T_R, "
                "skin %g m; CPU time, median of %d; threads %d\n",
                time_ms, skin, repeats, threads);
    std::printf("%-7s %-9s %8s %8s %7s %9s %6s %8s %9s %6s %10s %8s %9s %7s %8s %8s %16s\n",
                "flow_x", "contacts", "emitted", "deferred", "waited", "in_flight", "peak",
                "cpu_s", "ns/pstep", "fine", "rebuild/st", "pairs/p", "touching/p", "s-t", "s-s",
                "wall_s", "state_hash");
    for (const double f : factors)
      for (const Mode& mode : modes) {
        std::vector<Measure> runs;
        try {
          for (int k = 0; k < repeats; ++k)
            runs.push_back(run_flow(f, mode, 1e-3 * time_ms, skin));
        } catch (const std::exception& e) {
          std::printf("%-7g %-9s failed: %s\n", f, mode.label().c_str(), e.what());
          continue;
        }
        const Measure r = median(runs);
        // in_flight: shots present, averaged over fine steps; fine: the share of shot-steps
        // that took the fine step (1 without multi-rate stepping); touching/p: open contacts
        // (shot-shot and shot-target) per shot, sampled after each (macro) step.
        std::printf("%-7g %-9s %8zu %8zu %7zu %9.1f %6.0f %8.3f %9.2f %6.3f %10.4f %8.2f %9.4f "
                    "%7zu %8zu %8.3f %016llx\n",
                    f, mode.label().c_str(), r.emitted, r.deferred, r.waited,
                    r.particle_steps / r.steps,
                    r.peak_in_flight, r.cpu_s, r.ns_per_particle_step(),
                    r.fine_particle_steps / r.particle_steps, r.rebuilds / r.steps,
                    r.pairs_per_particle, r.touching_pairs, r.shot_target, r.shot_shot, r.wall_s,
                    static_cast<unsigned long long>(r.hash));
        std::fflush(stdout);
      }
  }
  const auto beds = parse_list(bed_text);
  if (!beds.empty()) {
    using BedSim = Simulation<double, HertzMindlinExact, FixedRestitution<double>,
                              HashedCellList<double>, ShotList<double>, CollisionCounter>;
    std::printf("# (b) dense bed on the plane z = 0, %llu steps, dt = 0.2 T_R, skin %g m, "
                "gravity; CPU time, median of %d; one shot-shot contact episode = %zu B; "
                "threads %d\n",
                static_cast<unsigned long long>(bed_steps), bed_skin, repeats,
                sizeof(BedSim::PairEpisode), threads);
    std::printf("%-8s %-9s %8s %9s %10s %8s %8s %10s %8s %9s %8s %16s\n", "shots", "contacts",
                "cpu_s", "ns/pstep", "ns/contact", "rebuilds", "pairs/p", "touching/p",
                "on_plane", "s-s_ended", "wall_s", "state_hash");
    for (const double nd : beds)
      for (const Mode& mode : modes) {
        const std::size_t n = std::size_t(nd);
        std::vector<Measure> runs;
        try {
          for (int k = 0; k < repeats; ++k) runs.push_back(run_bed(n, mode, bed_steps, bed_skin));
        } catch (const std::exception& e) {  // e.g. multi-rate's speed-cap check
          std::printf("%-8zu %-9s failed: %s\n", n, mode.label().c_str(), e.what());
          continue;
        }
        const Measure r = median(runs);
        // ns/contact: CPU time per open shot-shot contact per step.
        std::printf("%-8zu %-9s %8.3f %9.2f %10.2f %8.0f %8.2f %10.3f %8.0f %9zu %8.3f "
                    "%016llx\n",
                    n, mode.label().c_str(), r.cpu_s, r.ns_per_particle_step(),
                    r.ns_per_particle_step() / r.touching_pairs, r.rebuilds, r.pairs_per_particle,
                    r.touching_pairs, r.plane_contacts, r.shot_shot, r.wall_s,
                    static_cast<unsigned long long>(r.hash));
        std::fflush(stdout);
      }
  }
  return 0;
}
