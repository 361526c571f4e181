// A solver that embeds peendem: one 100 m/s impact of a 0.58 mm steel shot on a steel target,
// with the contact law composed at compile time.
#include <cstdio>
#include <peendem/peendem.hpp>

int main() {
  using namespace peendem;
  const auto steel = Material<double>::steel();  // 200 GPa, 0.3, 7800 kg/m^3
  const auto shot = Body<double>::solid_sphere(0.29e-3, steel.density());
  const auto pair = sphere_wall(steel, shot.radius, shot.mass, steel);

  ContactLaw<HertzNormal, ExactRestitution, MindlinTangential> law;
  law.damping.no_tension = true;  // the target never pulls the shot back
  const auto setup = impact_at_touch(shot, std::optional<Body<double>>{}, pair,
                                     /*speed*/ 100.0, /*angle of attack*/ 60.0,
                                     /*normal CoR*/ 0.4, /*tangential CoR*/ 0.4, /*friction*/ 0.3);
  const auto r = simulate_impact(law, setup, ResolvedContact{64});
  std::printf("CoR %.4f, peak force %.1f N, contact %.3g s\n", r.cor_normal,
              r.peak_normal_force, r.contact_duration);
  return std::abs(r.cor_normal - 0.4) < 1e-3 ? 0 : 1;
}
