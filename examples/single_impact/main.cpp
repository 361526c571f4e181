// single_impact: one impact of a shot on a flat target or on another shot, with the contact
// law chosen on the command line; prints the rebound and the contact's figures.
//
//   single_impact --json                      the paper's shot at 100 m/s on steel, CoR 0.4
//   single_impact --target sphere --velocity 200 --restitution 0.5 --friction 0.3 --angle 45
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "peendem/peendem.hpp"

namespace {

struct Options {
  std::string target = "plane";
  double radius = 0.29e-3, density = 7800, youngs = 200e9, poisson = 0.3;
  double target_youngs = 200e9, target_poisson = 0.3;
  double velocity = 100, angle = 90, restitution = 0.4;
  double tangential_restitution = -1;  // < 0: same as restitution
  double friction = 0;
  std::string damping = "exact";
  bool no_tension = false;
  double dt_fraction = 0.2;
  std::string stepping = "resolved";
  int steps_per_contact = 64;
  double touch_phase = 0.5;
  bool json = false;
};

template <class Law>
peendem::ImpactResult<double> run(Law law, const Options& o, const peendem::ImpactSetup<double>& setup,
                                  double dt, double elastic_duration) {
  law.damping.no_tension = o.no_tension;
  if (o.stepping == "fixed")
    return peendem::simulate_impact(law, setup, peendem::FixedStep{dt, o.touch_phase});
  return peendem::simulate_impact(
      law, setup, peendem::ResolvedContact::for_step(dt, elastic_duration, o.steps_per_contact));
}

template <class Damping>
peendem::ImpactResult<double> run_with(const Options& o, const peendem::ImpactSetup<double>& setup,
                                       double dt, double t_el) {
  using namespace peendem;
  if (o.friction > 0) return run(ContactLaw<HertzNormal, Damping, MindlinTangential>{}, o, setup, dt, t_el);
  return run(ContactLaw<HertzNormal, Damping, NoTangential>{}, o, setup, dt, t_el);
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{"peendem single_impact: one Hertz-Mindlin impact of a sphere on a plane or a sphere"};
  app.add_option("--target", o.target, "plane | sphere (two identical spheres head-on)")
      ->check(CLI::IsMember({"plane", "sphere"}));
  app.add_option("--radius", o.radius, "shot radius (m)");
  app.add_option("--density", o.density, "shot density (kg/m^3)");
  app.add_option("--youngs", o.youngs, "shot Young's modulus (Pa)");
  app.add_option("--poisson", o.poisson, "shot Poisson's ratio");
  app.add_option("--target-youngs", o.target_youngs, "target Young's modulus (Pa); 1e18 ~ rigid");
  app.add_option("--target-poisson", o.target_poisson, "target Poisson's ratio");
  app.add_option("--velocity", o.velocity, "impact speed (m/s); sphere target: relative speed");
  app.add_option("--angle", o.angle, "angle of attack (deg), 90 = normal");
  app.add_option("--restitution", o.restitution, "normal coefficient of restitution, (0, 1]");
  app.add_option("--tangential-restitution", o.tangential_restitution,
                 "tangential coefficient of restitution (default: the normal one)");
  app.add_option("--friction", o.friction, "Coulomb friction; > 0 switches on the Mindlin law");
  app.add_option("--damping", o.damping, "exact | tsuji")->check(CLI::IsMember({"exact", "tsuji"}));
  app.add_flag("--no-tension", o.no_tension, "keep the normal force non-negative");
  app.add_option("--dt-fraction", o.dt_fraction, "global step as a fraction of the Rayleigh step");
  app.add_option("--stepping", o.stepping,
                 "resolved (contact sub-stepped from the touch, peendem's default) | fixed "
                 "(the contact sampled by the global step, as EDEM/LIGGGHTS)")
      ->check(CLI::IsMember({"resolved", "fixed"}));
  app.add_option("--steps-per-contact", o.steps_per_contact,
                 "resolved stepping: least steps per elastic contact duration");
  app.add_option("--touch-phase", o.touch_phase, "fixed stepping: where in a step the touch falls [0,1)");
  app.add_flag("--json", o.json, "print one JSON object on stdout");
  CLI11_PARSE(app, argc, argv);

  try {
    using namespace peendem;
    peendem::require_in("dt_fraction", o.dt_fraction, 0.0, bound::open, 1.0, bound::closed);
    const Material<double> shot_material(o.youngs, o.poisson, o.density);
    const bool sphere = o.target == "sphere";
    const Material<double> target_material =
        sphere ? shot_material : Material<double>(o.target_youngs, o.target_poisson, 7800);
    peendem::require_positive("radius", o.radius);
    const auto shot = Body<double>::solid_sphere(o.radius, o.density);
    const auto pair = sphere ? sphere_sphere(shot_material, shot.radius, shot.mass, shot_material,
                                             shot.radius, shot.mass)
                             : sphere_wall(shot_material, shot.radius, shot.mass, target_material);
    const double et = o.tangential_restitution < 0 ? o.restitution : o.tangential_restitution;
    const auto setup = impact_at_touch<double>(shot, sphere ? std::optional(shot) : std::nullopt,
                                               pair, o.velocity, o.angle, o.restitution, et,
                                               o.friction);
    const double rayleigh = rayleigh_time_step(o.radius, shot_material);
    const double dt = o.dt_fraction * rayleigh;
    const double vn = o.velocity * std::sin(o.angle * std::numbers::pi / 180);
    const auto hertz = hertz_impact(pair, vn);

    const auto start = std::chrono::steady_clock::now();
    const auto r = o.damping == "exact" ? run_with<ExactRestitution>(o, setup, dt, hertz.contact_duration)
                                        : run_with<TsujiDamping>(o, setup, dt, hertz.contact_duration);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    // On a plane, the continuous-time contact's peak force and duration: what the steps
    // approach (the scene's impact records carry these for resolved contacts).
    std::optional<NormalImpactShape> continuous;
    if (!sphere) {
      const auto shape_with = [&]<class Damping>() {
        ContactLaw<HertzNormal, Damping, NoTangential> law{};
        law.damping.no_tension = o.no_tension;
        return continuous_wall_impact(law, pair, o.restitution, vn);
      };
      continuous = o.damping == "exact" ? shape_with.template operator()<ExactRestitution>()
                                        : shape_with.template operator()<TsujiDamping>();
    }

    nlohmann::json j;
    j["cor_normal"] = r.cor_normal;
    j["cor_tangential"] = r.cor_tangential;
    j["peak_normal_force_N"] = r.peak_normal_force;
    j["max_overlap_m"] = r.max_overlap;
    j["contact_duration_s"] = r.contact_duration;
    j["rebound_angular_velocity_rad_s"] = r.rebound_angular_velocity.norm();
    j["steps_in_contact"] = r.steps_in_contact;
    j["dt_s"] = dt;
    j["wall_seconds"] = wall;
    // Added context (not part of the stable list above, which stays as it is).
    j["contact_dt_s"] = r.contact_dt;
    j["stepping"] = o.stepping;
    j["damping"] = o.damping;
    j["rayleigh_time_step_s"] = rayleigh;
    j["hertz_elastic"] = {{"max_overlap_m", hertz.max_overlap},
                          {"peak_normal_force_N", hertz.peak_force},
                          {"contact_duration_s", hertz.contact_duration}};
    j["kinetic_energy_in_J"] = r.kinetic_energy_in;
    j["kinetic_energy_out_J"] = r.kinetic_energy_out;
    if (continuous)
      j["continuous_time"] = {{"peak_normal_force_N", continuous->peak_normal_force},
                              {"contact_duration_s", continuous->contact_duration}};
    if (o.json) {
      std::cout << j.dump() << "\n";
    } else {
      std::printf("impact at %.6g m/s, %.4g deg on %s (%s damping, %s stepping)\n", o.velocity,
                  o.angle, o.target.c_str(), o.damping.c_str(), o.stepping.c_str());
      std::printf("  cor_normal %.6f   cor_tangential %.6f\n", r.cor_normal, r.cor_tangential);
      std::printf("  peak force %.6g N (elastic Hertz %.6g)   max overlap %.6g m (%.6g)\n",
                  r.peak_normal_force, hertz.peak_force, r.max_overlap, hertz.max_overlap);
      std::printf("  contact %.6g s (%.6g) in %ld steps of %.4g s; rebound spin %.6g rad/s\n",
                  r.contact_duration, hertz.contact_duration, r.steps_in_contact, r.contact_dt,
                  r.rebound_angular_velocity.norm());
      if (continuous)
        std::printf("  continuous time: peak force %.6g N, contact %.6g s\n",
                    continuous->peak_normal_force, continuous->contact_duration);
    }
  } catch (const peendem::invalid_argument& e) {
    std::cerr << "single_impact: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "single_impact: " << e.what() << "\n";
    return 3;
  }
  return 0;
}
