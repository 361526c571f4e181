// error_vs_runtime: error of one 100 m/s impact of the paper's shot against the wall time it
// costs, as the step goes from 2 % to 60 % of the Rayleigh step.
//
// Rows: damping (tsuji = EDEM/LIGGGHTS recipe at a fixed step; exact-fixed = ExactRestitution's
// continuous-time map at a fixed step; exact-resolved = peendem's default, the contact
// sub-stepped from the touch with at least 64 steps or as many as the step gives).
// Errors: CoR against the prescribed value; peak force, duration and max overlap against the
// same model run at 0.1 % of the Rayleigh step. Fixed-step errors are averaged (in magnitude)
// over 16 touch phases, since where the touch falls in a step changes the result.
// Usage: error_vs_runtime [--no-tension]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "peendem/peendem.hpp"

using namespace peendem;

namespace {

struct Errors {
  double cor = 0, force = 0, duration = 0, overlap = 0, steps = 0, seconds = 0;
};

template <class Law, class Stepping>
ImpactResult<double> run(const Law& law, const ImpactSetup<double>& s, Stepping st) {
  return simulate_impact(law, s, st);
}

template <class Law>
Errors measure(const Law& law, const ImpactSetup<double>& setup, double e, double dt, double t_el,
               bool resolved, const ImpactResult<double>& ref) {
  Errors err;
  const int phases = resolved ? 1 : 16;
  const int repeats = 100, batches = 7;
  // Untimed first run: builds the restitution map this step count needs (once per process).
  if (resolved) run(law, setup, ResolvedContact::for_step(dt, t_el));
  for (int p = 0; p < phases; ++p) {
    const auto r = resolved ? run(law, setup, ResolvedContact::for_step(dt, t_el))
                            : run(law, setup, FixedStep{dt, (p + 0.5) / phases});
    err.cor += std::abs(r.cor_normal / e - 1) / phases;
    err.force += std::abs(r.peak_normal_force / ref.peak_normal_force - 1) / phases;
    err.duration += std::abs(r.contact_duration / ref.contact_duration - 1) / phases;
    err.overlap += std::abs(r.max_overlap / ref.max_overlap - 1) / phases;
    err.steps += double(r.steps_in_contact) / phases;
  }
  // Time per impact: the fastest of several batches (the least disturbed by other work).
  err.seconds = 1e9;
  double sink = 0;
  for (int b = 0; b < batches; ++b) {
    const auto start = std::chrono::steady_clock::now();
    for (int rep = 0; rep < repeats; ++rep)
      for (int p = 0; p < phases; ++p)
        sink += (resolved ? run(law, setup, ResolvedContact::for_step(dt, t_el))
                          : run(law, setup, FixedStep{dt, (p + 0.5) / phases}))
                    .cor_normal;
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    err.seconds = std::min(err.seconds, s / (repeats * phases));
  }
  if (sink == 42) std::printf(" ");  // keeps the timed work observable
  return err;
}

}  // namespace

int main(int argc, char** argv) {
  const bool no_tension = argc > 1 && std::strcmp(argv[1], "--no-tension") == 0;
  const auto steel = Material<double>::steel();
  const auto shot = Body<double>::solid_sphere(0.29e-3, 7800.0);
  const auto pair = sphere_wall(steel, shot.radius, shot.mass, steel);
  const double rayleigh = rayleigh_time_step(shot.radius, steel);
  const double speed = 100.0;
  std::printf("# error against run time, one impact of the paper's shot at %.0f m/s on steel%s\n",
              speed, no_tension ? ", force kept >= 0" : ", tension allowed");
  std::printf("# errors in %%; time per impact in microseconds (this machine, one core)\n");
  std::printf("%-6s %-6s %-5s %-15s %7s %9s %9s %9s %9s %9s\n", "e", "angle", "mu", "damping",
              "dt/T_R", "steps", "CoR", "F_peak", "t_c", "d_max");
  const double fractions[] = {0.02, 0.05, 0.1, 0.2, 0.3, 0.4, 0.6};
  struct Case {
    double e, angle, mu;
  };
  for (const Case c : {Case{0.4, 90, 0}, Case{0.763, 90, 0}, Case{0.4, 45, 0.3}, Case{0.763, 45, 0.3}}) {
    const auto setup = impact_at_touch<double>(shot, std::nullopt, pair, speed, c.angle, c.e, c.e, c.mu);
    const double vn = speed * std::sin(c.angle * std::numbers::pi / 180);
    const double t_el = hertz_contact_duration(pair, vn);
    auto table = [&](auto law, const char* name, bool resolved) {
      law.damping.no_tension = no_tension;
      const double fine = 0.001 * rayleigh;
      const auto ref = resolved ? run(law, setup, ResolvedContact::for_step(fine, t_el))
                                : run(law, setup, FixedStep{fine, 0.5});
      for (double f : fractions) {
        const double dt = f * rayleigh;
        if (!resolved && t_el / dt < minimum_stable_steps_per_contact) {
          std::printf("%-6.3f %-6.1f %-5.2f %-15s %7.2f   refused: step above the stable limit\n",
                      c.e, c.angle, c.mu, name, f);
          continue;
        }
        const auto err = measure(law, setup, c.e, dt, t_el, resolved, ref);
        std::printf("%-6.3f %-6.1f %-5.2f %-15s %7.2f %9.1f %9.4f %9.4f %9.4f %9.4f   %7.3f us\n",
                    c.e, c.angle, c.mu, name, f, err.steps, 100 * err.cor, 100 * err.force,
                    100 * err.duration, 100 * err.overlap, 1e6 * err.seconds);
      }
    };
    auto with = [&](auto tangential) {
      using Tan = decltype(tangential);
      table(ContactLaw<HertzNormal, TsujiDamping, Tan>{}, "tsuji", false);
      table(ContactLaw<HertzNormal, ExactRestitution, Tan>{}, "exact-fixed", false);
      table(ContactLaw<HertzNormal, ExactRestitution, Tan>{}, "exact-resolved", true);
    };
    if (c.mu > 0) with(MindlinTangential{});
    else with(NoTangential{});
  }
  return 0;
}
