// examples/common/scene_options.hpp: the shot-peening scene's options, shared by shot_peening
// and peen_to_fem: the embedded default scene (TOML), the TOML keys and command-line flags, the
// range checks, the scene (nozzle, 30 mm cube target, domain, time step) built from them, the
// choice of restitution model and pair source, and the "settings" block of the JSON summary.
// SI units except where a key says otherwise (mass_flow in kg/min, angle in degrees).
//
// Precedence: embedded default scene < program default overrides < scene file < flags. TOML
// keys are the flags' names in snake_case. Settings the paper leaves open, as chosen here:
// friction 0.3 (shot-target and shot-shot), no gravity, no drag, Hertz-Mindlin contacts with
// exact-restitution damping (continuous-time map), target = the 30 mm cube with its top face
// at z = 0 (faces, edges, corners), shots removed when they leave a box around face and nozzle
// or sink below the top face by more than a shot diameter. The shot diameter is a key
// (shot_diameter, default the paper's 0.58 mm steel shot); everything sized by the shot (its
// mass, the time step, the domain below the face, the pair skin, the coverage cell, the spot
// counter's region of influence of one shot diameter) follows the configured value.
#pragma once

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <toml++/toml.h>
#include <variant>

#include "peendem/contact/contact_law.hpp"
#include "peendem/core/detail/read_file.hpp"
#include "peendem/core/error.hpp"
#include "peendem/core/material.hpp"
#include "peendem/core/time_step.hpp"
#include "peendem/emit/circular_nozzle.hpp"
#include "peendem/geometry/stl.hpp"
#include "peendem/restitution/fixed.hpp"
#include "peendem/restitution/hardening_curve.hpp"
#include "peendem/restitution/impact_count_table.hpp"
#include "peendem/scene/simulation.hpp"
#include "peendem/spatial/cell_list.hpp"
#include "peendem/spatial/no_pairs.hpp"

namespace peendem_examples {

/// The paper's scene (scene.md): the embedded default, parsed by the same code as a user file.
inline constexpr const char* default_scene = R"(# shot_peening default: the paper's scene
velocity = 100.0          # m/s
angle = 90.0              # degrees, 90 = normal to the target
distance = 0.020          # m, nozzle exit to target along the axis
nozzle_diameter = 0.008   # m
shot_diameter = 0.58e-3   # m, steel shot (7800 kg/m^3): mass = rho pi d^3 / 6
mass_flow = 9.25          # kg/min
restitution = "fixed"     # fixed | table | hardening
cor = 0.4                 # shot-target CoR for "fixed"
shot_shot_cor = 0.5
friction = 0.3            # not given by the paper; our choice
shots = 10000
dt_fraction = 0.2         # of the Rayleigh time step
multi_rate = 32           # fine steps per macro step for free shots; 0 = every shot every step
ballistic_jumps = true    # multi-rate: active shots out of reach of everything skip fine steps
resolved_steps = 64       # steps per elastic duration of a resolved shot-target contact; 0 = sampled by dt
target_stl = ""           # STL of the part (m; peened face through the origin, facing +z); "" = the 30 mm cube
seed = 1
no_shot_shot = false
out = ""                  # output directory; empty: none
json = false
)";

struct Config {
  double velocity = 0, angle = 0, distance = 0, nozzle_diameter = 0, mass_flow = 0;
  double shot_diameter = 0;  ///< m
  std::string restitution;
  double cor = 0, shot_shot_cor = 0, friction = 0, dt_fraction = 0;
  std::int64_t shots = 0, seed = 0, multi_rate = 0;
  std::int64_t resolved_steps = 64;  ///< SceneSettings::resolved_steps_per_contact
  bool no_shot_shot = false, json = false;
  bool ballistic_jumps = true;  ///< multi-rate stepping's jumps of the active shots (MultiRate)
  std::string out, target_stl;
};

struct config_error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

namespace detail {
inline std::string type_name(const toml::node& node) {
  std::ostringstream out;
  out << node.type();
  return out.str();
}
inline double number_of(const toml::node& node, const std::string& key) {
  if (const auto v = node.value<double>(); v && (node.is_floating_point() || node.is_integer()))
    return *v;
  throw config_error(key + ": expected a number, got " + type_name(node));
}
inline std::int64_t integer_of(const toml::node& node, const std::string& key) {
  if (node.is_integer()) return *node.value<std::int64_t>();
  throw config_error(key + ": expected an integer, got " + type_name(node));
}
inline bool bool_of(const toml::node& node, const std::string& key) {
  if (node.is_boolean()) return *node.value<bool>();
  throw config_error(key + ": expected true or false, got " + type_name(node));
}
inline std::string string_of(const toml::node& node, const std::string& key) {
  if (node.is_string()) return *node.value<std::string>();
  throw config_error(key + ": expected a string, got " + type_name(node));
}
}  // namespace detail

/// Rejects a byte >= 0x80 outside strings and comments, naming the line: Debian's toml++ 3.3
/// reaches undefined behaviour on some such input (upstream issues 190 and 295; found by
/// tests/fuzz/fuzz_scene_toml.cpp), and no scene key is non-ASCII.
inline void require_ascii_outside_strings(std::string_view text, const std::string& source) {
  enum { plain, comment, basic, literal, basic_multi, literal_multi } state = plain;
  std::size_t line = 1;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char ch = text[i];
    const auto ahead = [&](std::string_view s) { return text.substr(i, s.size()) == s; };
    if (ch == '\n') {
      ++line;
      if (state == comment || state == basic || state == literal) state = plain;
      continue;
    }
    switch (state) {
      case plain:
        if (static_cast<unsigned char>(ch) >= 0x80)
          throw config_error(source + ":" + std::to_string(line) +
                             ": non-ASCII character outside a string or comment");
        if (ch == '#') state = comment;
        else if (ahead("\"\"\"")) state = basic_multi, i += 2;
        else if (ahead("'''")) state = literal_multi, i += 2;
        else if (ch == '"') state = basic;
        else if (ch == '\'') state = literal;
        break;
      case basic:
      case basic_multi:
        if (ch == '\\') ++i;  // an escape: the next character is not a quote
        else if (state == basic && ch == '"') state = plain;
        else if (state == basic_multi && ahead("\"\"\"")) state = plain, i += 2;
        break;
      case literal:
        if (ch == '\'') state = plain;
        break;
      case literal_multi:
        if (ahead("'''")) state = plain, i += 2;
        break;
      case comment:
        break;
    }
  }
}

/// The TOML file at `path` as a table: read whole (a missing file or a directory is refused
/// with the path and the reason), checked by require_ascii_outside_strings, parsed; every
/// failure is a config_error that names the file (and the line, for a parse error).
inline toml::table parse_toml_file(const std::string& path) {
  std::string reason;
  const std::optional<std::string> bytes = peendem::detail::read_whole_file(path, reason);
  if (!bytes) throw config_error(path + ": cannot be read (" + reason + ")");
  require_ascii_outside_strings(*bytes, path);
  try {
    return toml::parse(std::string_view(*bytes), std::string_view(path));
  } catch (const toml::parse_error& e) {
    std::ostringstream where;
    where << path << ":" << e.source().begin.line << ": " << e.description();
    throw config_error(where.str());
  }
}

/// Applies a parsed TOML table to the config; unknown keys and wrong types name the key.
inline void apply_toml(const toml::table& table, Config& c, const std::string& source) {
  using namespace detail;
  for (const auto& [key_view, node] : table) {
    const std::string key(key_view.str());
    if (key == "velocity") c.velocity = number_of(node, key);
    else if (key == "angle") c.angle = number_of(node, key);
    else if (key == "distance") c.distance = number_of(node, key);
    else if (key == "nozzle_diameter") c.nozzle_diameter = number_of(node, key);
    else if (key == "shot_diameter") c.shot_diameter = number_of(node, key);
    else if (key == "mass_flow") c.mass_flow = number_of(node, key);
    else if (key == "restitution") c.restitution = string_of(node, key);
    else if (key == "cor") c.cor = number_of(node, key);
    else if (key == "shot_shot_cor") c.shot_shot_cor = number_of(node, key);
    else if (key == "friction") c.friction = number_of(node, key);
    else if (key == "shots") c.shots = integer_of(node, key);
    else if (key == "dt_fraction") c.dt_fraction = number_of(node, key);
    else if (key == "seed") c.seed = integer_of(node, key);
    else if (key == "multi_rate") c.multi_rate = integer_of(node, key);
    else if (key == "ballistic_jumps") c.ballistic_jumps = bool_of(node, key);
    else if (key == "resolved_steps") c.resolved_steps = integer_of(node, key);
    else if (key == "no_shot_shot") c.no_shot_shot = bool_of(node, key);
    else if (key == "out") c.out = string_of(node, key);
    else if (key == "target_stl") c.target_stl = string_of(node, key);
    else if (key == "json") c.json = bool_of(node, key);
    else throw config_error(source + ": unknown key '" + key + "'");
  }
}

/// Range checks; messages name the key (peendem::invalid_argument) or say the allowed values.
inline void validate(const Config& c) {
  using namespace peendem;
  require_in("velocity", c.velocity, 0.0, bound::open, 1000.0, bound::closed);  // m/s
  require_in("angle", c.angle, 0.0, bound::open, 90.0, bound::closed);          // degrees
  // Shot diameter (m): (0.05 mm, 5 mm] brackets the media peened with (micro-shot from about
  // 0.05 mm to cast steel shot of about 2.8 mm) with room on both sides; below it the Rayleigh
  // step (proportional to the radius) makes runs very long, above it a shot is no longer small
  // against the 30 mm target and the nozzle. The shot must also fit in the bore.
  constexpr double smallest_shot = 0.05e-3, largest_shot = 5e-3;
  require_in("shot_diameter", c.shot_diameter, smallest_shot, bound::open, largest_shot, bound::closed);
  require_in("nozzle_diameter", c.nozzle_diameter, 0.0, bound::open, 0.1, bound::closed);
  if (!(c.shot_diameter < c.nozzle_diameter)) {
    using peendem::detail::format_value;
    peendem::detail::throw_out_of_range(
        "shot_diameter", format_value(c.shot_diameter),
        "(" + format_value(smallest_shot) + ", " + format_value(std::min(largest_shot, c.nozzle_diameter)) +
            "): below nozzle_diameter = " + format_value(c.nozzle_diameter) + " (the shot must fit in the bore)");
  }
  require_in("distance", c.distance, c.shot_diameter, bound::open, 1.0, bound::closed);  // m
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
  if (c.multi_rate != 0)
    require_in("multi_rate", c.multi_rate, std::int64_t(2), bound::closed, std::int64_t(100000),
               bound::closed);
  if (c.resolved_steps != 0)  // 0: every shot-target contact sampled by dt
    require_in("resolved_steps", c.resolved_steps, std::int64_t(8), bound::closed,
               std::int64_t(100000), bound::closed);
}

/// The scene flags on a CLI11 app, and the config they resolve to.
class SceneFlags {
public:
  /// Registers the positional scene file and every scene flag; `out_help` describes --out.
  SceneFlags(CLI::App& app, const std::string& out_help) {
    app.add_option("scene", scene_file_, "TOML scene file (keys: the flags in snake_case)");
    Config& f = flags_;
    add(app.add_option("--velocity", f.velocity, "shot speed v_i (m/s)"), [](Config& c, const Config& f) { c.velocity = f.velocity; });
    add(app.add_option("--angle", f.angle, "angle of attack (deg, 90 = normal)"), [](Config& c, const Config& f) { c.angle = f.angle; });
    add(app.add_option("--distance", f.distance, "nozzle-target distance (m)"), [](Config& c, const Config& f) { c.distance = f.distance; });
    add(app.add_option("--nozzle-diameter", f.nozzle_diameter, "nozzle inner diameter (m)"),
        [](Config& c, const Config& f) { c.nozzle_diameter = f.nozzle_diameter; });
    add(app.add_option("--shot-diameter", f.shot_diameter,
                       "steel shot diameter (m), in (5e-05, 0.005] and below the nozzle's"),
        [](Config& c, const Config& f) { c.shot_diameter = f.shot_diameter; });
    add(app.add_option("--mass-flow", f.mass_flow, "mass flow rate (kg/min)"), [](Config& c, const Config& f) { c.mass_flow = f.mass_flow; });
    add(app.add_option("--restitution", f.restitution,
                       "shot-target CoR: fixed | table (paper Table 1 by impact count) "
                       "| hardening (curve fitted to the table)"),
        [](Config& c, const Config& f) { c.restitution = f.restitution; });
    add(app.add_option("--cor", f.cor, "fixed shot-target CoR"), [](Config& c, const Config& f) { c.cor = f.cor; });
    add(app.add_option("--shot-shot-cor", f.shot_shot_cor, "shot-shot CoR"),
        [](Config& c, const Config& f) { c.shot_shot_cor = f.shot_shot_cor; });
    add(app.add_option("--friction", f.friction, "Coulomb friction (both kinds)"), [](Config& c, const Config& f) { c.friction = f.friction; });
    add(app.add_option("--shots", f.shots, "shots to emit"), [](Config& c, const Config& f) { c.shots = f.shots; });
    add(app.add_option("--dt-fraction", f.dt_fraction, "time step / Rayleigh step"),
        [](Config& c, const Config& f) { c.dt_fraction = f.dt_fraction; });
    add(app.add_option("--seed", f.seed, "emission seed"), [](Config& c, const Config& f) { c.seed = f.seed; });
    add(app.add_option("--multi-rate", f.multi_rate,
                       "multi-rate stepping: fine steps per macro step, in which shots that "
                       "cannot touch anything fly ballistically (0 = off, else 2..100000)"),
        [](Config& c, const Config& f) { c.multi_rate = f.multi_rate; });
    add(app.add_flag("--no-ballistic-jumps{false}", f.ballistic_jumps,
                     "multi-rate stepping without ballistic jumps: the active shots take every "
                     "fine step of a macro step, even out of reach of everything"),
        [](Config& c, const Config& f) { c.ballistic_jumps = f.ballistic_jumps; });
    add(app.add_option("--resolved-steps", f.resolved_steps,
                       "steps per elastic contact duration of a resolved shot-target contact "
                       "(0 = every contact sampled by dt, as EDEM and LIGGGHTS do; else "
                       "8..100000; fewer: faster, same CoR, cruder peak force)"),
        [](Config& c, const Config& f) { c.resolved_steps = f.resolved_steps; });
    add(app.add_flag("--no-shot-shot", f.no_shot_shot, "no shot-shot contacts"),
        [](Config& c, const Config& f) { c.no_shot_shot = f.no_shot_shot; });
    add(app.add_option("--out", f.out, out_help), [](Config& c, const Config& f) { c.out = f.out; });
    add(app.add_option("--target-stl", f.target_stl,
                       "STL file of the part to peen (ASCII or binary, metres, the face to peen "
                       "through the origin facing +z); default: the paper's 30 mm cube"),
        [](Config& c, const Config& f) { c.target_stl = f.target_stl; });
    add(app.add_flag("--json", f.json, "print one JSON object on stdout"), [](Config& c, const Config& f) { c.json = f.json; });
  }

  /// Default scene, then `program_defaults` (TOML text, may be empty), then the scene file,
  /// then the flags given; validated.
  [[nodiscard]] Config resolve(const std::string& program_defaults = "") const {
    Config c;
    apply_toml(toml::parse(std::string_view(default_scene), std::string_view("default scene")),
               c, "default scene");
    if (!program_defaults.empty())
      apply_toml(toml::parse(std::string_view(program_defaults), std::string_view("program defaults")),
                 c, "program defaults");
    if (!scene_file_.empty()) {
      const toml::table table = parse_toml_file(scene_file_);
      apply_toml(table, c, scene_file_);
    }
    for (const auto& [option, copy] : given_)
      if (option->count()) copy(c, flags_);
    validate(c);
    return c;
  }

private:
  using Copy = void (*)(Config&, const Config&);
  void add(CLI::Option* option, Copy copy) { given_.push_back({option, copy}); }

  std::string scene_file_;
  Config flags_;
  std::vector<std::pair<CLI::Option*, Copy>> given_;
};

/// The scene a config describes: the nozzle (aimed at the origin, shots travelling along +x
/// when oblique; shots of c.shot_diameter, their mass from the steel density) and the settings
/// (the 30 mm cube, top face z = 0, domain, time step, region of influence one shot diameter).
struct Scene {
  peendem::SceneSettings<double> settings;
  peendem::CircularNozzleParameters<double> nozzle;
  double shot_radius = 0, shot_mass = 0;
};

inline Scene build_scene(const Config& c) {
  using namespace peendem;
  using V3 = Eigen::Vector3d;
  const auto steel = Material<double>::steel();
  Scene scene;
  auto& nozzle = scene.nozzle;
  nozzle = paper_nozzle_parameters<double>(c.velocity, c.angle);
  nozzle.inner_diameter = c.nozzle_diameter;
  nozzle.shot_radius = 0.5 * c.shot_diameter;
  nozzle.shot_density = steel.density();
  nozzle.distance = c.distance;
  nozzle.mass_flow_rate = c.mass_flow / 60.0;
  nozzle.seed = std::uint64_t(c.seed);
  const CircularNozzle<double> probe(nozzle);  // validates; gives the exit point
  const double radius = nozzle.shot_radius;
  scene.shot_radius = radius;
  scene.shot_mass = probe.shot_mass();
  const double rayleigh = rayleigh_time_step(radius, steel);
  constexpr double min_steps_per_contact = 4.0;

  SceneSettings<double>& settings = scene.settings;
  settings.time_step = c.dt_fraction * rayleigh;
  settings.target = Box<double>(V3(-15e-3, -15e-3, -30e-3), V3(15e-3, 15e-3, 0));  // 30 mm cube
  V3 part_lower(-15e-3, -15e-3, 0), part_upper(15e-3, 15e-3, 0);
  if (!c.target_stl.empty()) {  // malformed files throw naming the line or byte offset
    MeshTarget<double> part(read_stl<double>(c.target_stl));
    part_lower = part.mesh().min_corner().cwiseMin(V3(0, 0, 0));
    part_upper = part.mesh().max_corner().cwiseMax(V3(0, 0, 0));
    settings.target = std::move(part);
  }
  settings.shot_target_friction = c.friction;
  settings.shot_shot_friction = c.friction;
  settings.shot_shot_restitution = c.shot_shot_cor;
  settings.shot_limit = std::size_t(c.shots);
  settings.multi_rate.substeps = int(c.multi_rate);
  settings.multi_rate.ballistic_jumps = c.ballistic_jumps;
  settings.resolved_steps_per_contact = int(c.resolved_steps);
  settings.influence_radius = c.shot_diameter;  // the paper's: one shot diameter
  // Around the nozzle exit: 2 mm (3.4 paper shot diameters), at least two shot diameters.
  const double margin = 0.5 * c.nozzle_diameter + std::max(2e-3, 2 * c.shot_diameter);
  const V3 exit = probe.exit_point();
  settings.domain_lower = V3(std::min(part_lower.x(), exit.x() - margin),
                             std::min(part_lower.y(), exit.y() - margin), part_lower.z() - 2 * radius);
  settings.domain_upper = V3(std::max(part_upper.x(), exit.x() + margin),
                             std::max(part_upper.y(), exit.y() + margin),
                             std::max(part_upper.z(), exit.z()) + margin);
  // An explicit Hertz step needs enough steps per contact (integrate/binary_impact.hpp: at
  // least 4); the fastest contact is shot-shot head-on at 2 v_i (shorter than shot-target at v_i).
  const auto shot_pair = sphere_sphere(steel, radius, probe.shot_mass(), steel, radius,
                                       probe.shot_mass());
  const double fastest = hertz_contact_duration(shot_pair, 2 * c.velocity);
  if (settings.time_step * min_steps_per_contact > fastest)
    throw config_error("dt_fraction = " + std::to_string(c.dt_fraction) +
                       " gives fewer than 4 steps per contact at 2 v_i; allowed range (0, " +
                       std::to_string(fastest / min_steps_per_contact / rayleigh) + "]");
  return scene;
}

/// The shot-target pair (Hertz contact radius of a dent): a shot on the flat steel target.
inline peendem::PairProperties<double> shot_target_pair(const Scene& scene) {
  using peendem::Material;
  const auto steel = Material<double>::steel();
  return peendem::sphere_wall(steel, scene.shot_radius, scene.shot_mass, steel);
}

/// The restitution model chosen at run time among the three the examples offer, as one type:
/// the programs then instantiate one scene per pair source instead of three (compile time and
/// binary size). A library user composes the one model a scene needs at compile time; here the
/// spot counter runs for the fixed CoR too (the impact log then carries the spot counts).
struct ChosenRestitution {
  static constexpr bool needs_spot_count = true;
  static constexpr bool needs_impact_conditions = false;  // none of the three reads them
  std::variant<peendem::FixedRestitution<double>, peendem::ImpactCountTable<double>,
               peendem::HardeningCurve<double>>
      model;
  [[nodiscard]] double normal(const peendem::ImpactInfo<double>& impact) const {
    return std::visit([&](const auto& m) { return double(m.normal(impact)); }, model);
  }
  [[nodiscard]] double tangential(const peendem::ImpactInfo<double>& impact) const {
    return std::visit([&](const auto& m) { return double(m.tangential(impact)); }, model);
  }
  /// Whether the chosen model reads the spot count (the fixed CoR does not).
  [[nodiscard]] bool reads_spot_count() const {
    return std::visit([](const auto& m) { return std::decay_t<decltype(m)>::needs_spot_count; },
                      model);
  }
};

/// Calls f(restitution, pairs) with the restitution model and pair source the config names.
template <class F>
decltype(auto) with_scene_policies(const Config& c, const Scene& scene, F&& f) {
  using namespace peendem;
  // One shot diameter: the pair list is rebuilt about every 50 fixed steps at 100 m/s instead of
  // every 6 (a quarter radius), and the pairs found are the same (README "Full scene").
  const double skin = 2.0 * scene.shot_radius;
  // Constructed as the chosen model, not assigned over another: GCC 12 misreads the variant's
  // assignment over a HardeningCurve as freeing a non-heap pointer (-Wfree-nonheap-object).
  const auto chosen = [&]() -> ChosenRestitution {
    if (c.restitution == "fixed") return {FixedRestitution<double>(c.cor)};
    if (c.restitution == "table") return {ImpactCountTable<double>{}};
    return {HardeningCurve<double>{}};
  };
  ChosenRestitution restitution = chosen();
  if (c.no_shot_shot) return f(restitution, NoPairs{});
  return f(restitution, HashedCellList<double>(skin));
}

/// The "settings" block of the JSON summary.
inline nlohmann::json settings_json(const Config& c, const Scene& scene) {
  const auto& s = scene.settings;
  return {{"velocity", c.velocity},
          {"angle", c.angle},
          {"distance", c.distance},
          {"nozzle_diameter", c.nozzle_diameter},
          {"shot_diameter", c.shot_diameter},
          {"mass_per_shot_kg", scene.shot_mass},
          {"mass_flow", c.mass_flow},
          {"restitution", c.restitution},
          {"cor", c.cor},
          {"shot_shot_cor", c.shot_shot_cor},
          {"friction", c.friction},
          {"shots", c.shots},
          {"dt_fraction", c.dt_fraction},
          {"time_step_s", s.time_step},
          {"seed", c.seed},
          {"multi_rate", c.multi_rate},
          {"ballistic_jumps", c.ballistic_jumps},
          {"resolved_steps", c.resolved_steps},
          {"no_shot_shot", c.no_shot_shot},
          {"gravity", false},
          {"contact_law", "Hertz-Mindlin, exact-restitution damping"},
          {"target", c.target_stl.empty()
                         ? "30 mm cube, top face at z = 0 (geometry/walls.hpp Box: faces, edges, corners)"
                         : "triangle mesh " + c.target_stl + " (faces, edges, vertices; sampled by dt)"},
          {"domain_lower_m", {s.domain_lower.x(), s.domain_lower.y(), s.domain_lower.z()}},
          {"domain_upper_m", {s.domain_upper.x(), s.domain_upper.y(), s.domain_upper.z()}}};
}

/// A step callback printing "\r..." progress to stderr when it is a terminal, at most twice a
/// second; `impacts(sim)` gives the shot-target impacts so far.
template <class ImpactCount>
class TerminalProgress {
public:
  TerminalProgress(std::int64_t shots, ImpactCount impacts)
      : shots_(shots), impacts_(impacts), enabled_(isatty(STDERR_FILENO)),
        start_(std::chrono::steady_clock::now()), last_(start_) {}

  template <class Sim>
  void operator()(const Sim& s) {
    if (!enabled_ || s.steps() % 1024 != 0) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::milliseconds(500)) return;
    last_ = now;
    const double wall = std::chrono::duration<double>(now - start_).count();
    const double done = double(s.shots_emitted()) / double(shots_);
    std::fprintf(stderr, "\r%zu/%lld shots, %zu impacts, %.0f shots/s, ~%.0f s left   ",
                 s.shots_emitted(), static_cast<long long>(shots_), std::size_t(impacts_(s)),
                 s.shots_emitted() / wall, done > 0 ? wall * (1 - done) / done : 0.0);
  }
  /// Clears the progress line.
  void finish() const {
    if (enabled_) std::fprintf(stderr, "\r%80s\r", "");
  }

private:
  std::int64_t shots_;
  ImpactCount impacts_;
  bool enabled_;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace peendem_examples
