// examples/common/study_runs.hpp: a study file (TOML) -> the list of independent scene runs it
// asks for, one run -> its record (every summary figure of `shot_peening --json` plus a few
// derived ones), and the seed statistics (mean, Student-t 95 % confidence interval). Shared
// by peen_study and peen_optimise. SI units except where a key says otherwise (mass_flow in
// kg/min, angle in degrees).
//
// A study file is a scene file (scene_options.hpp keys, plus `influence_radius` below) with
// tables the programs read:
//   [sweep]     axis = [v1, v2, ...]  or  axis = { from = a, to = b, step = s }  (or count = n)
//               axes: velocity angle distance nozzle_diameter shot_diameter mass_flow
//               restitution cor shot_shot_cor friction dt_fraction influence_radius shots
//               multi_rate resolved_steps; the grid is their cartesian product, axes in this
//               order (the first outermost).
//   [study]     seeds = [1, 2, 3] or seeds = N (1..N); out = "DIR"; paper = "angle" |
//               "distance" | "velocity" | "table2" | "figure8" (for --compare-paper);
//               coverage_target = 0.98; plots = true
//   [optimise]  read by peen_optimise (examples/peen_optimise), ignored here.
// `influence_radius` (m) is the spot counter's region of influence; by default one shot
// diameter of the run (the paper's definition; build_scene sets it so, and shot_peening always
// runs with it), so a shot_diameter sweep moves it along. Given in the file or swept, it is
// that value whatever the shot diameter; scene_options.hpp has no key for it, so the study sets
// SceneSettings::influence_radius after build_scene. At equal mass_flow a smaller
// shot_diameter means more shots per second (m_dot / (rho pi d^3 / 6)).
#pragma once

#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <sstream>
#include <string>
#include <toml++/toml.h>
#include <variant>
#include <vector>

#include "peendem/core/detail/write_number.hpp"
#include "peendem/core/error.hpp"
#include "scene_options.hpp"
#include "scene_run.hpp"

namespace peendem_examples {

/// The scene of one run: the scene config plus the study-only key.
struct RunSettings {
  Config config;
  std::optional<double> influence_radius;  ///< m; empty: one shot diameter (config.shot_diameter)

  /// The region of influence the run uses.
  [[nodiscard]] double influence() const { return influence_radius.value_or(config.shot_diameter); }
};

using AxisValue = std::variant<double, std::int64_t, std::string>;

struct SweepAxis {
  std::string key;
  std::vector<AxisValue> values;
};

/// Swept keys, in the order the grid nests them.
inline const std::vector<std::string>& sweep_keys() {
  static const std::vector<std::string> keys{
      "velocity", "angle",       "distance", "nozzle_diameter", "shot_diameter", "mass_flow",
      "restitution", "cor", "shot_shot_cor", "friction", "dt_fraction", "influence_radius",
      "shots", "multi_rate", "resolved_steps"};
  return keys;
}

/// Sweep keys whose values are integers (lists of them, never ranges).
inline bool integer_sweep_key(const std::string& key) {
  return key == "shots" || key == "multi_rate" || key == "resolved_steps";
}
/// Sweep keys given as lists only: the integers and the restitution model's name. The rest
/// are numbers, which also take ranges (and peen_optimise's bounds).
inline bool list_only_sweep_key(const std::string& key) {
  return key == "restitution" || integer_sweep_key(key);
}

struct StudySpec {
  RunSettings base;
  std::vector<SweepAxis> axes;
  std::vector<std::int64_t> seeds;
  std::string out, paper;
  double coverage_target = 0.98;
  bool plots = true;
  toml::table optimise;  ///< the [optimise] table, as read (peen_optimise validates it)
};

namespace detail {

inline std::string axis_text(const AxisValue& v) {
  if (const auto* s = std::get_if<std::string>(&v)) return *s;
  std::ostringstream out;
  if (const auto* i = std::get_if<std::int64_t>(&v)) out << *i;
  else peendem::detail::write_number(out, std::get<double>(v));
  return out.str();
}

inline AxisValue axis_value(const toml::node& node, const std::string& key) {
  const std::string name = "sweep." + key;
  if (key == "restitution") return string_of(node, name);
  if (integer_sweep_key(key)) return integer_of(node, name);
  return number_of(node, name);
}

/// `{ from = a, to = b, step = s }` or `{ from, to, count }`: a + i s up to b (inclusive within
/// 1e-9 of a step), or count points evenly from a to b.
inline std::vector<AxisValue> axis_range(const toml::table& range, const std::string& key) {
  std::optional<double> from, to, step;
  std::optional<std::int64_t> count;
  for (const auto& [k, node] : range) {
    const std::string name = key + "." + std::string(k.str());
    if (k == "from") from = number_of(node, name);
    else if (k == "to") to = number_of(node, name);
    else if (k == "step") step = number_of(node, name);
    else if (k == "count") count = integer_of(node, name);
    else throw config_error("sweep." + key + ": unknown key '" + std::string(k.str()) +
                            "' (a range has from, to and step or count)");
  }
  if (list_only_sweep_key(key))
    throw config_error("sweep." + key + ": give a list, not a range");
  if (!from || !to || (step.has_value() == count.has_value()))
    throw config_error("sweep." + key + ": a range needs from, to and exactly one of step, count");
  std::vector<AxisValue> values;
  if (count) {
    peendem::require_in("sweep." + key + ".count", *count, std::int64_t(1), peendem::bound::closed,
                        std::int64_t(100000), peendem::bound::closed);
    for (std::int64_t i = 0; i < *count; ++i)
      values.emplace_back(*count == 1 ? *from : *from + (*to - *from) * double(i) / double(*count - 1));
    return values;
  }
  if (!(*step > 0) || !(*to >= *from))
    throw config_error("sweep." + key + ": a range needs step > 0 and to >= from");
  const double n = std::floor((*to - *from) / *step + 1e-9);
  if (n > 100000) throw config_error("sweep." + key + ": more than 100000 values");
  for (std::int64_t i = 0; i <= std::int64_t(n); ++i) values.emplace_back(*from + double(i) * *step);
  return values;
}

}  // namespace detail

/// Sets one key of a run's settings (scene keys through scene_options.hpp's apply_toml, so
/// they take the same types and names).
inline void set_key(RunSettings& run, const std::string& key, const AxisValue& value) {
  if (key == "influence_radius") {
    run.influence_radius = std::get<double>(value);
    return;
  }
  toml::table t;
  std::visit([&](const auto& v) { t.insert(key, v); }, value);
  apply_toml(t, run.config, "sweep");
}

/// Range checks of a run's settings (the scene's, then influence_radius); builds the scene.
inline Scene checked_scene(const RunSettings& run) {
  validate(run.config);
  peendem::require_in("influence_radius", run.influence(), 0.0, peendem::bound::open, 0.03,
                      peendem::bound::closed);
  Scene scene = build_scene(run.config);
  scene.settings.influence_radius = run.influence();
  return scene;
}

/// Reads a study file (parse_toml_file), its scene keys over the default scene.
inline StudySpec read_study(const std::string& path) {
  const toml::table table = parse_toml_file(path);
  StudySpec spec;
  Config& c = spec.base.config;
  apply_toml(toml::parse(std::string_view(default_scene), std::string_view("default scene")), c,
             "default scene");
  toml::table scene_keys;
  for (const auto& [key_view, node] : table) {
    const std::string key(key_view.str());
    if (key == "sweep" || key == "study" || key == "optimise") {
      if (!node.is_table()) throw config_error(key + ": expected a table, got " + detail::type_name(node));
    } else if (key == "influence_radius") {
      spec.base.influence_radius = detail::number_of(node, key);
    } else if (key == "out" || key == "json") {
      throw config_error(path + ": key '" + key + "' is not a study key (the study's output "
                         "directory is [study] out or --out)");
    } else {
      scene_keys.insert(key, node);
    }
  }
  apply_toml(scene_keys, c, path);
  if (const toml::table* study = table["study"].as_table())
    for (const auto& [key_view, node] : *study) {
      const std::string key = "study." + std::string(key_view.str());
      if (key_view == "seeds") {
        if (node.is_integer()) {
          const auto n = *node.value<std::int64_t>();
          peendem::require_in(key, n, std::int64_t(1), peendem::bound::closed, std::int64_t(100000),
                              peendem::bound::closed);
          for (std::int64_t s = 1; s <= n; ++s) spec.seeds.push_back(s);
        } else if (const toml::array* list = node.as_array(); list && !list->empty()) {
          for (const auto& seed : *list) spec.seeds.push_back(detail::integer_of(seed, key));
        } else {
          throw config_error(key + ": expected a non-empty list of integers or a count, got " +
                             detail::type_name(node));
        }
      } else if (key_view == "out") spec.out = detail::string_of(node, key);
      else if (key_view == "paper") spec.paper = detail::string_of(node, key);
      else if (key_view == "coverage_target") spec.coverage_target = detail::number_of(node, key);
      else if (key_view == "plots") spec.plots = detail::bool_of(node, key);
      else throw config_error(path + ": unknown key '" + key + "'");
    }
  if (!spec.paper.empty() && spec.paper != "angle" && spec.paper != "distance" &&
      spec.paper != "velocity" && spec.paper != "table2" && spec.paper != "figure8")
    throw config_error("study.paper = \"" + spec.paper +
                       "\" is not one of angle, distance, velocity, table2, figure8");
  peendem::require_in("study.coverage_target", spec.coverage_target, 0.0, peendem::bound::open, 1.0,
                      peendem::bound::open);
  if (spec.seeds.empty()) spec.seeds.push_back(c.seed);
  if (const toml::table* sweep = table["sweep"].as_table()) {
    for (const auto& [key_view, node] : *sweep) {
      const std::string key(key_view.str());
      if (std::find(sweep_keys().begin(), sweep_keys().end(), key) == sweep_keys().end()) {
        std::string known;
        for (const auto& k : sweep_keys()) known += (known.empty() ? "" : ", ") + k;
        throw config_error(path + ": unknown key 'sweep." + key + "' (sweepable: " + known + ")");
      }
      SweepAxis axis{key, {}};
      if (const toml::array* list = node.as_array()) {
        for (const auto& v : *list) axis.values.push_back(detail::axis_value(v, key));
      } else if (const toml::table* range = node.as_table()) {
        axis.values = detail::axis_range(*range, key);
      } else {
        throw config_error("sweep." + key + ": expected a list or a range table, got " +
                           detail::type_name(node));
      }
      if (axis.values.empty()) throw config_error("sweep." + key + ": no values");
      spec.axes.push_back(std::move(axis));
    }
    std::sort(spec.axes.begin(), spec.axes.end(), [](const SweepAxis& a, const SweepAxis& b) {
      const auto& k = sweep_keys();
      return std::find(k.begin(), k.end(), a.key) < std::find(k.begin(), k.end(), b.key);
    });
  }
  if (const toml::table* optimise = table["optimise"].as_table()) spec.optimise = *optimise;
  return spec;
}

/// The grid's points (cartesian product of the axes, first axis outermost), each validated.
inline std::vector<RunSettings> study_points(const StudySpec& spec) {
  std::vector<RunSettings> points{spec.base};
  for (const SweepAxis& axis : spec.axes) {
    std::vector<RunSettings> next;
    for (const RunSettings& p : points)
      for (const AxisValue& v : axis.values) {
        RunSettings q = p;
        set_key(q, axis.key, v);
        next.push_back(std::move(q));
      }
    points = std::move(next);
  }
  for (const RunSettings& p : points) (void)checked_scene(p);  // fail before any run
  return points;
}

/// The parameter columns of every run row: all keys that define the run (so a row says the
/// shot_peening flags that reproduce it), then the seed.
inline std::vector<std::string> parameter_columns() {
  return {"velocity",      "angle",    "distance",    "nozzle_diameter", "shot_diameter",
          "mass_flow",     "restitution", "cor",      "shot_shot_cor", "friction",
          "dt_fraction",   "no_shot_shot", "influence_radius", "shots",  "multi_rate",
          "resolved_steps"};
}
inline std::vector<std::string> parameter_values(const RunSettings& run) {
  const Config& c = run.config;
  const auto num = [](double v) {
    std::ostringstream out;
    peendem::detail::write_number(out, v);
    return out.str();
  };
  return {num(c.velocity),      num(c.angle),    num(c.distance),    num(c.nozzle_diameter),
          num(c.shot_diameter), num(c.mass_flow), c.restitution,     num(c.cor),
          num(c.shot_shot_cor), num(c.friction), num(c.dt_fraction), c.no_shot_shot ? "true" : "false",
          num(run.influence()), std::to_string(c.shots), std::to_string(c.multi_rate),
          std::to_string(c.resolved_steps)};
}

/// One run's figures, in a fixed order; a figure without a value (no impact, no steady state)
/// is empty.
struct RunRecord {
  std::vector<std::pair<std::string, std::optional<double>>> figures;
  double wall_seconds = 0;  ///< not a figure: it varies run to run

  [[nodiscard]] std::optional<double> get(const std::string& name) const {
    for (const auto& [n, v] : figures)
      if (n == name) return v;
    throw std::out_of_range("no figure '" + name + "'");
  }
  /// Text that reads back to the same record (numbers round-trip): what MPI ranks exchange.
  [[nodiscard]] std::string serialise() const {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& [n, v] : figures) j.push_back({n, v ? nlohmann::json(*v) : nlohmann::json()});
    return nlohmann::json{{"figures", j}, {"wall_seconds", wall_seconds}}.dump();
  }
  static RunRecord parse(const std::string& text) {
    const auto j = nlohmann::json::parse(text);
    RunRecord r;
    for (const auto& f : j.at("figures"))
      r.figures.emplace_back(f.at(0).get<std::string>(),
                             f.at(1).is_null() ? std::nullopt : std::optional<double>(f.at(1).get<double>()));
    r.wall_seconds = j.at("wall_seconds").get<double>();
    return r;
  }
};

/// Time at which the coverage first reaches `target`; past the run's end, the Avrami
/// extrapolation t_end ln(1 - target) / ln(1 - C_end) (coverage 1 - exp(-k t) at a steady
/// impact rate). Empty without impacts.
inline std::optional<double> coverage_time(const SceneResults& r, double target) {
  for (const auto& row : r.coverage_rows)
    if (row.coverage >= target) return row.time;
  if (r.coverage_rows.empty() || !(r.final_coverage > 0)) return std::nullopt;
  return r.coverage_rows.back().time * std::log1p(-target) / std::log1p(-r.final_coverage);
}

/// The derived figures run_record appends, in its order.
inline const std::vector<std::string>& derived_figure_names() {
  static const std::vector<std::string> names{"final_coverage", "coverage_reached", "coverage_time_s",
                                              "shot_mass_kg", "shot_shot_per_shot", "shot_target_per_shot"};
  return names;
}

/// The figure names of a record, without running: the summary object's keys (of an empty
/// result) then the derived ones.
inline std::vector<std::string> record_figure_names(const RunSettings& run) {
  const Scene scene = checked_scene(run);
  std::vector<std::string> names;
  const nlohmann::json summary = summary_json(run.config, scene, SceneResults{});  // outlives items()
  for (const auto& [name, value] : summary.items())
    if (name != "settings" && name != "wall_seconds") names.push_back(name);
  for (const auto& d : derived_figure_names()) names.push_back(d);
  return names;
}

/// Runs one scene (no terminal progress) and records its figures: those of `shot_peening
/// --json` (its summary object without "settings" and "wall_seconds", in that object's key
/// order), then the derived ones: final_coverage (of the nozzle footprint), coverage_reached
/// (0/1), coverage_time_s (coverage_time above), shot_mass_kg (emitted), shot_shot_per_shot and
/// shot_target_per_shot (collisions per emitted shot).
inline RunRecord run_record(const RunSettings& run, std::int64_t seed, double coverage_target) {
  RunSettings seeded = run;
  seeded.config.seed = seed;
  seeded.config.out.clear();
  seeded.config.json = false;
  const Scene scene = checked_scene(seeded);
  const SceneResults r = run_configured_scene(seeded.config, scene, false, false);
  const nlohmann::json summary = summary_json(seeded.config, scene, r);
  RunRecord record;
  for (const auto& [name, value] : summary.items()) {
    if (name == "settings" || name == "wall_seconds") continue;
    record.figures.emplace_back(name, value.is_number() ? std::optional<double>(value.get<double>())
                                                        : std::nullopt);
  }
  const double shots = double(r.shots_emitted);
  const bool reached = !r.coverage_rows.empty() && r.final_coverage >= coverage_target;
  const std::optional<double> derived[] = {
      r.final_coverage, reached ? 1.0 : 0.0, coverage_time(r, coverage_target), shots * scene.shot_mass,
      shots > 0 ? std::optional(r.shot_shot / shots) : std::nullopt,
      shots > 0 ? std::optional(r.shot_target / shots) : std::nullopt};
  for (std::size_t i = 0; i < derived_figure_names().size(); ++i)
    record.figures.emplace_back(derived_figure_names()[i], derived[i]);
  record.wall_seconds = r.wall_seconds;
  return record;
}

/// Mean and Student-t 95 % confidence interval of the mean over the values present.
struct SeedStatistics {
  std::size_t count = 0;
  std::optional<double> mean, ci_low, ci_high;  ///< CI needs two values
};

/// t quantile: the 0.975 quantile of Student's t with n - 1 degrees of freedom.
inline double student_t_975(std::size_t n) {
  return boost::math::quantile(boost::math::students_t_distribution<double>(double(n - 1)), 0.975);
}

inline SeedStatistics seed_statistics(const std::vector<std::optional<double>>& values) {
  SeedStatistics s;
  double sum = 0;
  for (const auto& v : values)
    if (v) sum += *v, ++s.count;
  if (s.count == 0) return s;
  const double mean = sum / double(s.count);
  s.mean = mean;
  if (s.count < 2) return s;
  double squares = 0;
  for (const auto& v : values)
    if (v) squares += (*v - mean) * (*v - mean);
  const double half = student_t_975(s.count) * std::sqrt(squares / double(s.count - 1) / double(s.count));
  s.ci_low = mean - half, s.ci_high = mean + half;
  return s;
}

/// A CSV field: an integer as one (counts), else the shortest round-trip number; nothing
/// when there is no value.
inline void write_field(std::ostream& out, const std::optional<double>& v) {
  if (!v) return;
  if (*v == std::floor(*v) && std::abs(*v) < 1e15) out << static_cast<long long>(*v);
  else peendem::detail::write_number(out, *v);
}

}  // namespace peendem_examples
