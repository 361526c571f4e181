// shot_peening: the paper's shot-peening scene (Murugaratnam & Utili), configurable by a TOML
// file and flags, reporting what the paper reports. SI units except where a key says otherwise
// (mass_flow in kg/min, angle in degrees).
//
//   shot_peening [scene.toml] [--velocity V] [--angle DEG] [--distance M] [--nozzle-diameter M]
//                [--mass-flow KG_PER_MIN] [--restitution fixed|table|hardening] [--cor E]
//                [--shot-shot-cor E] [--friction MU] [--shots N] [--dt-fraction F] [--seed S]
//                [--no-shot-shot] [--out DIR] [--json]
//
// Precedence: embedded default scene < scene file < flags. TOML keys are the flags' names in
// snake_case. Settings the paper leaves open, as chosen here (printed in every summary):
// friction 0.3 (shot-target and shot-shot), no gravity, no drag, Hertz-Mindlin contacts with
// exact-restitution damping (continuous-time map), target = the 30 mm cube with its top face
// at z = 0 (faces, edges, corners), shots removed when they leave a box around face and nozzle
// or sink below the top face by more than a shot diameter.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <toml++/toml.h>

#include "peendem/contact/contact_law.hpp"
#include "peendem/core/time_step.hpp"
#include "peendem/emit/circular_nozzle.hpp"
#include "peendem/observe/impact_log.hpp"
#include "peendem/observe/speed_windows.hpp"
#include "peendem/observe/statistics.hpp"
#include "peendem/restitution/fixed.hpp"
#include "peendem/restitution/hardening_curve.hpp"
#include "peendem/restitution/impact_count_table.hpp"
#include "peendem/scene/simulation.hpp"
#include "peendem/spatial/cell_list.hpp"
#include "peendem/spatial/no_pairs.hpp"

namespace {

using namespace peendem;
using V3 = Eigen::Vector3d;

/// The paper's scene (scene.md): the embedded default, parsed by the same code as a user file.
constexpr const char* default_scene = R"(# shot_peening default: the paper's scene
velocity = 100.0          # m/s
angle = 90.0              # degrees, 90 = normal to the target
distance = 0.020          # m, nozzle exit to target along the axis
nozzle_diameter = 0.008   # m
mass_flow = 9.25          # kg/min
restitution = "fixed"     # fixed | table | hardening
cor = 0.4                 # shot-target CoR for "fixed"
shot_shot_cor = 0.5
friction = 0.3            # not given by the paper; our choice
shots = 10000
dt_fraction = 0.2         # of the Rayleigh time step
seed = 1
no_shot_shot = false
out = ""                  # directory for impacts.csv and summary.json; empty: none
json = false
)";

struct Config {
  double velocity = 0, angle = 0, distance = 0, nozzle_diameter = 0, mass_flow = 0;
  std::string restitution;
  double cor = 0, shot_shot_cor = 0, friction = 0, dt_fraction = 0;
  std::int64_t shots = 0, seed = 0;
  bool no_shot_shot = false, json = false;
  std::string out;
};

struct config_error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string type_name(const toml::node& node) {
  std::ostringstream out;
  out << node.type();
  return out.str();
}
double number_of(const toml::node& node, const std::string& key) {
  if (const auto v = node.value<double>(); v && (node.is_floating_point() || node.is_integer()))
    return *v;
  throw config_error(key + ": expected a number, got " + type_name(node));
}
std::int64_t integer_of(const toml::node& node, const std::string& key) {
  if (node.is_integer()) return *node.value<std::int64_t>();
  throw config_error(key + ": expected an integer, got " + type_name(node));
}
bool bool_of(const toml::node& node, const std::string& key) {
  if (node.is_boolean()) return *node.value<bool>();
  throw config_error(key + ": expected true or false, got " + type_name(node));
}
std::string string_of(const toml::node& node, const std::string& key) {
  if (node.is_string()) return *node.value<std::string>();
  throw config_error(key + ": expected a string, got " + type_name(node));
}

/// Applies a parsed TOML table to the config; unknown keys and wrong types name the key.
void apply_toml(const toml::table& table, Config& c, const std::string& source) {
  for (const auto& [key_view, node] : table) {
    const std::string key(key_view.str());
    if (key == "velocity") c.velocity = number_of(node, key);
    else if (key == "angle") c.angle = number_of(node, key);
    else if (key == "distance") c.distance = number_of(node, key);
    else if (key == "nozzle_diameter") c.nozzle_diameter = number_of(node, key);
    else if (key == "mass_flow") c.mass_flow = number_of(node, key);
    else if (key == "restitution") c.restitution = string_of(node, key);
    else if (key == "cor") c.cor = number_of(node, key);
    else if (key == "shot_shot_cor") c.shot_shot_cor = number_of(node, key);
    else if (key == "friction") c.friction = number_of(node, key);
    else if (key == "shots") c.shots = integer_of(node, key);
    else if (key == "dt_fraction") c.dt_fraction = number_of(node, key);
    else if (key == "seed") c.seed = integer_of(node, key);
    else if (key == "no_shot_shot") c.no_shot_shot = bool_of(node, key);
    else if (key == "out") c.out = string_of(node, key);
    else if (key == "json") c.json = bool_of(node, key);
    else throw config_error(source + ": unknown key '" + key + "'");
  }
}

/// Range checks; messages name the key (peendem::invalid_argument) or say the allowed values.
void validate(const Config& c) {
  const double diameter = 0.58e-3;
  require_in("velocity", c.velocity, 0.0, bound::open, 1000.0, bound::closed);  // m/s
  require_in("angle", c.angle, 0.0, bound::open, 90.0, bound::closed);          // degrees
  require_in("distance", c.distance, diameter, bound::open, 1.0, bound::closed);  // m
  require_in("nozzle_diameter", c.nozzle_diameter, diameter, bound::open, 0.1, bound::closed);
  require_in("mass_flow", c.mass_flow, 0.0, bound::open, 1000.0, bound::closed);  // kg/min
  if (c.restitution != "fixed" && c.restitution != "table" && c.restitution != "hardening")
    throw config_error("restitution = \"" + c.restitution +
                       "\" is not one of fixed, table, hardening");
  require_restitution("cor", c.cor);
  require_restitution("shot_shot_cor", c.shot_shot_cor);
  require_in("friction", c.friction, 0.0, bound::closed, 10.0, bound::closed);
  require_in("shots", c.shots, std::int64_t(1), bound::closed, std::int64_t(100000000),
             bound::closed);
  require_in("dt_fraction", c.dt_fraction, 0.0, bound::open, 1.0, bound::closed);
  require_in("seed", c.seed, std::int64_t(0), bound::closed,
             std::numeric_limits<std::int64_t>::max(), bound::closed);
}

struct Results {
  std::size_t shots_emitted = 0, shot_target = 0, shot_shot = 0;
  double energy_target = 0, energy_shot = 0, mean_speed = 0, mean_normal_speed = 0;
  double retained_fraction = 0, simulated_seconds = 0, wall_seconds = 0;
  std::uint64_t particle_steps = 0, steps = 0;
  std::optional<std::size_t> steady_state;
  std::string csv;
};

template <class Restitution, class Pairs>
Results run_scene(const Config& c, const SceneSettings<double>& settings,
                  const CircularNozzleParameters<double>& nozzle, Restitution restitution,
                  Pairs pairs) {
  Simulation sim(settings, HertzMindlinExact{}, std::move(restitution), std::move(pairs),
                 CircularNozzle<double>(nozzle), ImpactLog<double>{}, CollisionCounter{},
                 EnergyDissipation<double>{}, ImpactSpeedStatistics<double>(c.velocity),
                 ImpactSpeedWindows<double>(c.velocity));
  const bool progress = isatty(STDERR_FILENO);
  const auto start = std::chrono::steady_clock::now();
  auto last_report = start;
  sim.run({}, [&](const auto& s) {
    if (!progress || s.steps() % 1024 != 0) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_report < std::chrono::milliseconds(500)) return;
    last_report = now;
    const double wall = std::chrono::duration<double>(now - start).count();
    const double done = double(s.shots_emitted()) / double(c.shots);
    std::fprintf(stderr, "\r%zu/%lld shots, %zu impacts, %.0f shots/s, ~%.0f s left   ",
                 s.shots_emitted(), static_cast<long long>(c.shots),
                 s.template observer<CollisionCounter>().shot_target, s.shots_emitted() / wall,
                 done > 0 ? wall * (1 - done) / done : 0.0);
  });
  if (progress) std::fprintf(stderr, "\r%80s\r", "");
  Results r;
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto& counts = sim.template observer<CollisionCounter>();
  const auto& energy = sim.template observer<EnergyDissipation<double>>();
  const auto& speeds = sim.template observer<ImpactSpeedStatistics<double>>();
  r.shots_emitted = sim.shots_emitted();
  r.shot_target = counts.shot_target;
  r.shot_shot = counts.shot_shot;
  r.energy_target = energy.shot_target;
  r.energy_shot = energy.shot_shot;
  r.mean_speed = speeds.mean_impact_speed();
  r.mean_normal_speed = speeds.mean_normal_impact_speed();
  r.retained_fraction = speeds.retained_speed_fraction();
  r.steady_state = sim.template observer<ImpactSpeedWindows<double>>().steady_state_impact_number();
  r.simulated_seconds = sim.time();
  r.particle_steps = sim.particle_steps();
  r.steps = sim.steps();
  if (!c.out.empty()) {
    std::ostringstream csv;
    sim.template observer<ImpactLog<double>>().write_csv(csv);
    r.csv = csv.str();
  }
  return r;
}

int run(int argc, char** argv) {
  CLI::App app{"The paper's shot-peening scene (Murugaratnam & Utili) with peendem"};
  std::string scene_file;
  Config flags;
  app.add_option("scene", scene_file, "TOML scene file (keys: the flags in snake_case)");
  auto* o_velocity = app.add_option("--velocity", flags.velocity, "shot speed v_i (m/s)");
  auto* o_angle = app.add_option("--angle", flags.angle, "angle of attack (deg, 90 = normal)");
  auto* o_distance = app.add_option("--distance", flags.distance, "nozzle-target distance (m)");
  auto* o_nozzle = app.add_option("--nozzle-diameter", flags.nozzle_diameter,
                                  "nozzle inner diameter (m)");
  auto* o_flow = app.add_option("--mass-flow", flags.mass_flow, "mass flow rate (kg/min)");
  auto* o_rest = app.add_option("--restitution", flags.restitution,
                                "shot-target CoR: fixed | table (paper Table 1 by impact count) "
                                "| hardening (curve fitted to the table)");
  auto* o_cor = app.add_option("--cor", flags.cor, "fixed shot-target CoR");
  auto* o_sscor = app.add_option("--shot-shot-cor", flags.shot_shot_cor, "shot-shot CoR");
  auto* o_friction = app.add_option("--friction", flags.friction, "Coulomb friction (both kinds)");
  auto* o_shots = app.add_option("--shots", flags.shots, "shots to emit");
  auto* o_dt = app.add_option("--dt-fraction", flags.dt_fraction, "time step / Rayleigh step");
  auto* o_seed = app.add_option("--seed", flags.seed, "emission seed");
  auto* o_noss = app.add_flag("--no-shot-shot", flags.no_shot_shot, "no shot-shot contacts");
  auto* o_out = app.add_option("--out", flags.out, "write DIR/impacts.csv and DIR/summary.json");
  auto* o_json = app.add_flag("--json", flags.json, "print one JSON object on stdout");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  Config c;
  apply_toml(toml::parse(std::string_view(default_scene), std::string_view("default scene")), c, "default scene");
  if (!scene_file.empty()) {
    toml::table table;
    try {
      table = toml::parse_file(scene_file);
    } catch (const toml::parse_error& e) {
      std::ostringstream where;
      where << scene_file << ":" << e.source().begin.line << ": " << e.description();
      throw config_error(where.str());
    }
    apply_toml(table, c, scene_file);
  }
  if (o_velocity->count()) c.velocity = flags.velocity;
  if (o_angle->count()) c.angle = flags.angle;
  if (o_distance->count()) c.distance = flags.distance;
  if (o_nozzle->count()) c.nozzle_diameter = flags.nozzle_diameter;
  if (o_flow->count()) c.mass_flow = flags.mass_flow;
  if (o_rest->count()) c.restitution = flags.restitution;
  if (o_cor->count()) c.cor = flags.cor;
  if (o_sscor->count()) c.shot_shot_cor = flags.shot_shot_cor;
  if (o_friction->count()) c.friction = flags.friction;
  if (o_shots->count()) c.shots = flags.shots;
  if (o_dt->count()) c.dt_fraction = flags.dt_fraction;
  if (o_seed->count()) c.seed = flags.seed;
  if (o_noss->count()) c.no_shot_shot = flags.no_shot_shot;
  if (o_out->count()) c.out = flags.out;
  if (o_json->count()) c.json = flags.json;
  validate(c);

  // The nozzle and the scene.
  const auto steel = Material<double>::steel();
  auto nozzle = paper_nozzle_parameters<double>(c.velocity, c.angle);
  nozzle.inner_diameter = c.nozzle_diameter;
  nozzle.distance = c.distance;
  nozzle.mass_flow_rate = c.mass_flow / 60.0;
  nozzle.seed = std::uint64_t(c.seed);
  const CircularNozzle<double> probe(nozzle);  // validates; gives the exit point
  const double radius = nozzle.shot_radius;
  const double rayleigh = rayleigh_time_step(radius, steel);
  constexpr double min_steps_per_contact = 4.0;

  SceneSettings<double> settings;
  settings.time_step = c.dt_fraction * rayleigh;
  settings.target = Box<double>(V3(-15e-3, -15e-3, -30e-3), V3(15e-3, 15e-3, 0));  // 30 mm cube
  settings.shot_target_friction = c.friction;
  settings.shot_shot_friction = c.friction;
  settings.shot_shot_restitution = c.shot_shot_cor;
  settings.shot_limit = std::size_t(c.shots);
  const double margin = 0.5 * c.nozzle_diameter + 2e-3;
  const V3 exit = probe.exit_point();
  settings.domain_lower = V3(std::min(-15e-3, exit.x() - margin), std::min(-15e-3, exit.y() - margin),
                             -2 * radius);
  settings.domain_upper = V3(std::max(15e-3, exit.x() + margin), std::max(15e-3, exit.y() + margin),
                             exit.z() + margin);
  // An explicit Hertz step needs (integrate/binary_impact.hpp: at least 4 steps per contact) enough steps per contact; the fastest contact is shot-shot
  // head-on at 2 v_i (shorter than shot-target at v_i).
  const auto shot_pair = sphere_sphere(steel, radius, probe.shot_mass(), steel, radius,
                                       probe.shot_mass());
  const double fastest = hertz_contact_duration(shot_pair, 2 * c.velocity);
  if (settings.time_step * min_steps_per_contact > fastest)
    throw config_error("dt_fraction = " + std::to_string(c.dt_fraction) +
                       " gives fewer than 4 steps per contact at 2 v_i; allowed range (0, " +
                       std::to_string(fastest / min_steps_per_contact / rayleigh) + "]");

  Results r;
  const double skin = 0.25 * radius;
  const auto dispatch = [&](auto restitution) {
    if (c.no_shot_shot) return run_scene(c, settings, nozzle, restitution, NoPairs{});
    return run_scene(c, settings, nozzle, restitution, HashedCellList<double>(skin));
  };
  if (c.restitution == "fixed") r = dispatch(FixedRestitution<double>(c.cor));
  else if (c.restitution == "table") r = dispatch(ImpactCountTable<double>{});
  else r = dispatch(HardeningCurve<double>{});

  nlohmann::json j;
  j["shots_emitted"] = r.shots_emitted;
  j["shot_target_collisions"] = r.shot_target;
  j["shot_shot_collisions"] = r.shot_shot;
  j["energy_loss_shot_target_J"] = r.energy_target;
  j["energy_loss_shot_shot_J"] = r.energy_shot;
  j["mean_impact_velocity_m_s"] = r.mean_speed;  // NaN (no impact) is written as null
  j["mean_normal_impact_velocity_m_s"] = r.mean_normal_speed;
  j["fraction_impacts_ge_90pct_vi"] = r.retained_fraction;
  // Windows of 500 impacts whose mean v_imp / v_i moves by <= 2 % (observe/speed_windows.hpp).
  if (r.steady_state) j["steady_state_impact_number"] = *r.steady_state;
  else j["steady_state_impact_number"] = nullptr;
  j["simulated_seconds"] = r.simulated_seconds;
  j["particle_steps"] = r.particle_steps;
  j["steps"] = r.steps;
  j["wall_seconds"] = r.wall_seconds;
  j["settings"] = {{"velocity", c.velocity},
                   {"angle", c.angle},
                   {"distance", c.distance},
                   {"nozzle_diameter", c.nozzle_diameter},
                   {"mass_flow", c.mass_flow},
                   {"restitution", c.restitution},
                   {"cor", c.cor},
                   {"shot_shot_cor", c.shot_shot_cor},
                   {"friction", c.friction},
                   {"shots", c.shots},
                   {"dt_fraction", c.dt_fraction},
                   {"time_step_s", settings.time_step},
                   {"seed", c.seed},
                   {"no_shot_shot", c.no_shot_shot},
                   {"gravity", false},
                   {"contact_law", "Hertz-Mindlin, exact-restitution damping"},
                   {"target", "30 mm cube, top face at z = 0 (geometry/walls.hpp Box: faces, edges, corners)"},
                   {"domain_lower_m", {settings.domain_lower.x(), settings.domain_lower.y(),
                                       settings.domain_lower.z()}},
                   {"domain_upper_m", {settings.domain_upper.x(), settings.domain_upper.y(),
                                       settings.domain_upper.z()}}};
  if (!c.out.empty()) {
    const std::filesystem::path dir(c.out);
    std::filesystem::create_directories(dir);
    std::ofstream csv(dir / "impacts.csv");
    csv << r.csv;
    std::ofstream summary(dir / "summary.json");
    summary << j.dump(2) << '\n';
    if (!csv || !summary) throw config_error("out: could not write to " + dir.string());
  }
  if (c.json) {
    std::cout << j.dump() << '\n';
  } else {
    std::cout << "shot_peening: v_i " << c.velocity << " m/s, angle " << c.angle
              << " deg, distance " << c.distance << " m, nozzle " << c.nozzle_diameter
              << " m, " << c.mass_flow << " kg/min, restitution " << c.restitution
              << (c.restitution == "fixed" ? " " + std::to_string(c.cor) : std::string())
              << ", shot-shot " << c.shot_shot_cor << (c.no_shot_shot ? " (off)" : "")
              << ", friction " << c.friction << ", dt " << settings.time_step << " s ("
              << c.dt_fraction << " T_R), no gravity\n"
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
  try {
    return run(argc, argv);
  } catch (const peendem::invalid_argument& e) {
    std::cerr << "shot_peening: error: " << e.what() << '\n';
  } catch (const config_error& e) {
    std::cerr << "shot_peening: error: " << e.what() << '\n';
  } catch (const std::exception& e) {
    std::cerr << "shot_peening: error: " << e.what() << '\n';
  }
  return 2;
}
