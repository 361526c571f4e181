// peen_optimise: the peening parameters that best meet a target, on the seed-averaged figures
// of the shot-peening scene (shot_peening's scene and figures), with NLopt; serial or across
// MPI ranks (each evaluation's seeds spread over the ranks).
//
//   peen_optimise STUDY.toml [--out DIR] [--max-evaluations N] [--shots N]
//   mpirun -np 3 peen_optimise STUDY.toml ...
//
// The file is a study file (examples/common/study_runs.hpp: scene keys, influence_radius) with
//   [optimise]
//   objective = "mean_normal_impact_velocity_m_s"  # any figure of a peen_study runs.csv row
//   sense = "maximise"                             # or "minimise"
//   per_shot_mass = false       # divide the objective by the emitted shot mass (per kg of shot)
//   seeds = [1, 2, 3]           # or N (1..N): the objective is the mean over these seeds
//   max_evaluations = 30
//   x_tolerance = 1e-3          # stop when a step moves every parameter < this x its range
//   coverage_target = 0.98      # for the coverage_time_s figure
//   out = "DIR"
//   [optimise.bounds]           # the parameters: any numeric sweep key (study_runs.hpp)
//   angle = [35.0, 90.0]
//   [optimise.start]            # optional; default the middle of the bounds
//   angle = 45.0
//   [[optimise.constraints]]    # optional; each: a figure's seed mean kept <= max and/or >= min
//   figure = "shot_shot_per_shot"
//   max = 1.0
// Algorithm: BOBYQA (NLopt LN_BOBYQA) without constraints, COBYLA (LN_COBYLA) with. Both are
// derivative-free: the seed mean is piecewise constant in the parameters (a collision happens
// or not), so finite-difference gradients are meaningless; BOBYQA's quadratic model uses the
// bounds directly and needs few evaluations; COBYLA is NLopt's derivative-free method for
// nonlinear inequality constraints. Parameters are scaled to [0, 1] over their bounds, so one
// trust-region radius suits parameters in degrees and in metres alike. Every evaluation uses
// the same seeds (common random numbers), so differences between points are not seed noise.
//
// Writes DIR/history.csv (one row per evaluation: parameters, objective mean and 95 % CI,
// constraint means, feasible, best so far), DIR/runs.csv (every run's figures) and gnuplot
// PNGs: DIR/history.png (objective against evaluation) and DIR/objective_vs_<param>.png.
// Evaluation 1 is always the start point.
// Prints progress on stderr and the best point on stdout.
#include <nlopt.hpp>

#include <CLI/CLI.hpp>
#include <chrono>
#include <exception>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "exit_code.hpp"
#include "gnuplot.hpp"
#include "mpi_batch.hpp"
#include "study_runs.hpp"

namespace {

using namespace peendem_examples;
namespace fs = std::filesystem;

struct Constraint {
  std::string figure;
  std::optional<double> min, max;
};

struct Problem {
  StudySpec spec;
  std::vector<std::string> parameters;
  std::vector<double> lower, upper, start;
  std::string objective, sense = "maximise", out;
  bool per_shot_mass = false;
  std::vector<std::int64_t> seeds{1};
  std::int64_t max_evaluations = 30;
  double x_tolerance = 1e-3;
  std::vector<Constraint> constraints;
};

double number(const toml::node& node, const std::string& key) { return detail::number_of(node, key); }

Problem read_problem(const std::string& path) {
  Problem p;
  p.spec = read_study(path);
  const toml::table& t = p.spec.optimise;
  if (t.empty()) throw config_error(path + ": no [optimise] table");
  std::map<std::string, double> start;
  for (const auto& [key_view, node] : t) {
    const std::string key = "optimise." + std::string(key_view.str());
    if (key_view == "objective") p.objective = detail::string_of(node, key);
    else if (key_view == "sense") p.sense = detail::string_of(node, key);
    else if (key_view == "per_shot_mass") p.per_shot_mass = detail::bool_of(node, key);
    else if (key_view == "max_evaluations") p.max_evaluations = detail::integer_of(node, key);
    else if (key_view == "x_tolerance") p.x_tolerance = number(node, key);
    else if (key_view == "coverage_target") p.spec.coverage_target = number(node, key);
    else if (key_view == "out") p.out = detail::string_of(node, key);
    else if (key_view == "seeds") {
      p.seeds.clear();
      if (node.is_integer()) {
        const auto n = *node.value<std::int64_t>();
        peendem::require_in(key, n, std::int64_t(1), peendem::bound::closed, std::int64_t(10000),
                            peendem::bound::closed);
        for (std::int64_t s = 1; s <= n; ++s) p.seeds.push_back(s);
      } else if (const toml::array* list = node.as_array(); list && !list->empty()) {
        for (const auto& s : *list) p.seeds.push_back(detail::integer_of(s, key));
      } else {
        throw config_error(key + ": expected a non-empty list of integers or a count, got " +
                           detail::type_name(node));
      }
    } else if (key_view == "bounds") {
      const toml::table* bounds = node.as_table();
      if (!bounds) throw config_error(key + ": expected a table, got " + detail::type_name(node));
      for (const auto& [name_view, range] : *bounds) {
        const std::string name(name_view.str());
        if (list_only_sweep_key(name) ||
            std::find(sweep_keys().begin(), sweep_keys().end(), name) == sweep_keys().end())
          throw config_error(path + ": unknown key '" + key + "." + name +
                             "' (a bound is on a numeric sweep key, study_runs.hpp)");
        const toml::array* pair = range.as_array();
        if (!pair || pair->size() != 2)
          throw config_error(key + "." + name + ": expected [lower, upper], got " + detail::type_name(range));
        const double lo = number(*pair->get(0), key + "." + name), hi = number(*pair->get(1), key + "." + name);
        if (!(lo < hi)) throw config_error(key + "." + name + ": lower bound must be below the upper");
        p.parameters.push_back(name), p.lower.push_back(lo), p.upper.push_back(hi);
      }
    } else if (key_view == "start") {
      const toml::table* s = node.as_table();
      if (!s) throw config_error(key + ": expected a table, got " + detail::type_name(node));
      for (const auto& [name, value] : *s) start[std::string(name.str())] = number(value, key + "." + std::string(name.str()));
    } else if (key_view == "constraints") {
      const toml::array* list = node.as_array();
      if (!list || !list->is_array_of_tables())
        throw config_error(key + ": expected an array of tables ([[optimise.constraints]])");
      for (const auto& item : *list) {
        Constraint c;
        for (const auto& [k, v] : *item.as_table()) {
          const std::string name = key + "." + std::string(k.str());
          if (k == "figure") c.figure = detail::string_of(v, name);
          else if (k == "min") c.min = number(v, name);
          else if (k == "max") c.max = number(v, name);
          else throw config_error(path + ": unknown key '" + name + "'");
        }
        if (c.figure.empty() || (!c.min && !c.max))
          throw config_error(key + ": each constraint needs a figure and a min or a max");
        p.constraints.push_back(c);
      }
    } else {
      throw config_error(path + ": unknown key '" + key + "'");
    }
  }
  if (p.objective.empty()) throw config_error("optimise.objective: missing");
  if (p.sense != "maximise" && p.sense != "minimise")
    throw config_error("optimise.sense = \"" + p.sense + "\" is not one of maximise, minimise");
  if (p.parameters.empty()) throw config_error("optimise.bounds: no parameter to optimise");
  peendem::require_in("optimise.max_evaluations", p.max_evaluations, std::int64_t(1), peendem::bound::closed,
                      std::int64_t(100000), peendem::bound::closed);
  peendem::require_in("optimise.x_tolerance", p.x_tolerance, 0.0, peendem::bound::open, 1.0, peendem::bound::open);
  for (std::size_t i = 0; i < p.parameters.size(); ++i) {
    const auto s = start.find(p.parameters[i]);
    p.start.push_back(s == start.end() ? 0.5 * (p.lower[i] + p.upper[i]) : s->second);
    if (s != start.end()) start.erase(s);
    peendem::require_in("optimise.start." + p.parameters[i], p.start[i], p.lower[i], peendem::bound::closed,
                        p.upper[i], peendem::bound::closed);
  }
  if (!start.empty())
    throw config_error(path + ": unknown key 'optimise.start." + start.begin()->first + "' (not in optimise.bounds)");
  // Fail on an impossible corner or an unknown figure before the first run.
  for (int corner = 0; corner < 2; ++corner) {
    RunSettings r = p.spec.base;
    for (std::size_t i = 0; i < p.parameters.size(); ++i)
      set_key(r, p.parameters[i], corner ? p.upper[i] : p.lower[i]);
    (void)checked_scene(r);
  }
  const std::vector<std::string> figures = record_figure_names(p.spec.base);
  std::vector<std::string> asked{p.objective};
  for (const Constraint& c : p.constraints) asked.push_back(c.figure);
  for (const std::string& f : asked)
    if (std::find(figures.begin(), figures.end(), f) == figures.end()) {
      std::string known;
      for (const auto& k : figures) known += (known.empty() ? "" : ", ") + k;
      throw config_error("optimise: no figure '" + f + "' (figures: " + known + ")");
    }
  return p;
}

std::string num(double v) {
  std::ostringstream out;
  peendem::detail::write_number(out, v);
  return out.str();
}

struct Evaluation {
  std::vector<double> x;  ///< parameters, in their units
  SeedStatistics objective;
  std::vector<SeedStatistics> constraints;
  double value = 0;  ///< the optimised value (objective mean, maybe per kg)
  bool feasible = true;
};

int run(int argc, char** argv, const MpiSession& mpi) {
  CLI::App app{"Peening parameters that best meet a target (NLopt BOBYQA / COBYLA; serial or MPI)"};
  std::string file, out;
  std::int64_t max_evaluations = 0, shots = 0;
  app.add_option("study", file, "study TOML file with an [optimise] table")->required();
  app.add_option("--out", out, "output directory (default [optimise] out, else peen_optimise_out)");
  app.add_option("--max-evaluations", max_evaluations, "instead of the file's");
  app.add_option("--shots", shots, "shots per run instead of the file's");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return mpi.root() ? app.exit(e) : 0;
  }
  Problem p = read_problem(file);
  if (max_evaluations) p.max_evaluations = max_evaluations;
  if (shots) p.spec.base.config.shots = shots;
  const fs::path dir = !out.empty() ? fs::path(out) : fs::path(p.out.empty() ? "peen_optimise_out" : p.out);
  const std::size_t n = p.parameters.size();
  const bool constrained = !p.constraints.empty();
  nlopt::opt opt(constrained ? nlopt::LN_COBYLA : nlopt::LN_BOBYQA, unsigned(n));
  const std::string algorithm = constrained ? "COBYLA (NLopt LN_COBYLA)" : "BOBYQA (NLopt LN_BOBYQA)";
  if (mpi.root())
    std::cerr << "peen_optimise: " << (p.sense == "maximise" ? "maximise " : "minimise ") << p.objective
              << (p.per_shot_mass ? " per kg of shot" : "") << " over " << n << " parameter(s), "
              << p.seeds.size() << " seeds x " << p.spec.base.config.shots << " shots per evaluation, "
              << algorithm << ", " << mpi.size() << (mpi.size() == 1 ? " process\n" : " MPI ranks\n");

  std::vector<Evaluation> history;
  std::vector<std::string> run_rows;  // runs.csv rows
  std::vector<std::string> figure_names;
  std::map<std::vector<double>, std::size_t> seen;  // COBYLA asks f and each constraint at one x
  std::optional<std::size_t> best;
  const auto start_time = std::chrono::steady_clock::now();
  const auto better = [&](const Evaluation& a, const Evaluation& b) {
    if (a.feasible != b.feasible) return a.feasible;
    return p.sense == "maximise" ? a.value > b.value : a.value < b.value;
  };
  const auto evaluate = [&](const std::vector<double>& unit) -> const Evaluation& {
    if (const auto it = seen.find(unit); it != seen.end()) return history[it->second];
    Evaluation e;
    RunSettings settings = p.spec.base;
    for (std::size_t i = 0; i < n; ++i) {
      // Clamp: the scaled bounds are [0, 1], but rounding must never leave the user's range.
      e.x.push_back(std::clamp(p.lower[i] + unit[i] * (p.upper[i] - p.lower[i]), p.lower[i], p.upper[i]));
      set_key(settings, p.parameters[i], e.x[i]);
    }
    const std::vector<std::string> texts = run_batch(mpi, p.seeds.size(), [&](std::size_t s) {
      return run_record(settings, p.seeds[s], p.spec.coverage_target).serialise();
    });
    std::vector<RunRecord> records;
    for (const auto& t : texts) records.push_back(RunRecord::parse(t));
    if (figure_names.empty())
      for (const auto& [name, v] : records.front().figures) figure_names.push_back(name);
    const auto stats = [&](const std::string& figure, bool per_kg) {
      std::vector<std::optional<double>> values;
      for (const auto& r : records) {
        auto v = r.get(figure);
        if (v && per_kg) *v /= *r.get("shot_mass_kg");
        values.push_back(v);
      }
      return seed_statistics(values);
    };
    e.objective = stats(p.objective, p.per_shot_mass);
    // No value (no impact at all): the worst possible, so the optimiser moves away.
    e.value = e.objective.mean.value_or(p.sense == "maximise" ? -1e300 : 1e300);
    for (const Constraint& c : p.constraints) {
      e.constraints.push_back(stats(c.figure, false));
      const double m = e.constraints.back().mean.value_or(std::nan(""));
      // Within NLopt's constraint tolerance (1e-6 of the limit, below) counts as met.
      e.feasible = e.feasible && (!c.min || m >= *c.min - 1e-6 * std::abs(*c.min)) &&
                   (!c.max || m <= *c.max + 1e-6 * std::abs(*c.max));
    }
    for (std::size_t s = 0; s < records.size(); ++s) {
      std::ostringstream row;
      row << history.size() << ',';
      for (double x : e.x) row << num(x) << ',';
      row << p.seeds[s];
      for (const auto& [name, v] : records[s].figures) {
        row << ',';
        write_field(row, v);
      }
      run_rows.push_back(row.str());
    }
    seen[unit] = history.size();
    history.push_back(e);
    if (!best || better(history.back(), history[*best])) best = history.size() - 1;
    if (mpi.root()) {
      std::string point;
      for (std::size_t i = 0; i < n; ++i) point += (i ? ", " : "") + p.parameters[i] + " " + num(e.x[i]);
      std::fprintf(stderr, "peen_optimise: evaluation %zu (%s): %s %.6g%s; best %.6g (evaluation %zu), %.0f s\n",
                   history.size(), point.c_str(), p.objective.c_str(), e.value,
                   e.feasible ? "" : " (infeasible)", history[*best].value, *best + 1,
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count());
    }
    return history.back();
  };

  // NLopt calls plain functions: each gets the evaluator and what it asks of the evaluation.
  // An exception (a failed run, on every rank alike) stops NLopt and is rethrown after it.
  using Evaluate = decltype(evaluate);
  std::exception_ptr failure;
  struct Callback {
    const Evaluate* evaluate;
    nlopt::opt* opt;
    std::exception_ptr* failure;
    const Problem* problem;
    std::optional<std::size_t> constraint;  // empty: the objective
    bool upper;  // the max side (m - max <= 0), else the min side (min - m <= 0)
  };
  const auto call = [](const std::vector<double>& x, std::vector<double>&, void* data) {
    const auto& cb = *static_cast<const Callback*>(data);
    try {
      const Evaluation& e = (*cb.evaluate)(x);
      if (!cb.constraint) return e.value;
      const Constraint& c = cb.problem->constraints[*cb.constraint];
      const double m = e.constraints[*cb.constraint].mean.value_or(1e300);
      // Relative to the limit, so the constraint tolerance below is relative.
      return cb.upper ? (m - *c.max) / std::max(std::abs(*c.max), 1e-300)
                      : (*c.min - m) / std::max(std::abs(*c.min), 1e-300);
    } catch (...) {
      *cb.failure = std::current_exception();
      cb.opt->force_stop();
      return 0.0;
    }
  };
  std::vector<Callback> callbacks{{&evaluate, &opt, &failure, &p, std::nullopt, false}};
  for (std::size_t c = 0; c < p.constraints.size(); ++c) {
    if (p.constraints[c].max) callbacks.push_back({&evaluate, &opt, &failure, &p, c, true});
    if (p.constraints[c].min) callbacks.push_back({&evaluate, &opt, &failure, &p, c, false});
  }
  if (p.sense == "maximise") opt.set_max_objective(call, &callbacks[0]);
  else opt.set_min_objective(call, &callbacks[0]);
  for (std::size_t i = 1; i < callbacks.size(); ++i) opt.add_inequality_constraint(call, &callbacks[i], 1e-6);
  opt.set_lower_bounds(std::vector<double>(n, 0.0));
  opt.set_upper_bounds(std::vector<double>(n, 1.0));
  opt.set_initial_step(std::vector<double>(n, 0.25));  // a quarter of each range
  opt.set_xtol_abs(p.x_tolerance);
  opt.set_maxeval(int(p.max_evaluations));
  std::vector<double> unit(n);
  for (std::size_t i = 0; i < n; ++i) unit[i] = (p.start[i] - p.lower[i]) / (p.upper[i] - p.lower[i]);
  double value = 0;
  std::string result;
  // The start point as given is evaluation 1 (BOBYQA moves a start closer than its first step
  // to a bound onto the step's distance, so its own first point may differ).
  evaluate(unit);
  try {
    result = std::to_string(int(opt.optimize(unit, value)));
  } catch (const nlopt::roundoff_limited&) {
    result = "roundoff limited";
  } catch (const nlopt::forced_stop&) {
    if (failure) std::rethrow_exception(failure);
    throw;
  }
  if (history.empty()) throw std::runtime_error("NLopt stopped before the first evaluation");
  if (!mpi.root()) return 0;

  // history.csv, runs.csv, plots.
  fs::create_directories(dir);
  std::ostringstream h;
  h << "evaluation";
  for (const auto& name : p.parameters) h << ',' << name;
  h << ',' << p.objective << (p.per_shot_mass ? "_per_kg" : "") << "_mean,ci95_low,ci95_high";
  for (const auto& c : p.constraints) h << ",constraint_" << c.figure << "_mean";
  h << ",feasible,best_so_far\n";
  std::optional<std::size_t> best_so_far;
  for (std::size_t i = 0; i < history.size(); ++i) {
    const Evaluation& e = history[i];
    if (!best_so_far || better(e, history[*best_so_far])) best_so_far = i;
    h << i + 1;
    for (double x : e.x) h << ',' << num(x);
    h << ',';
    write_field(h, e.objective.mean);
    h << ',';
    write_field(h, e.objective.ci_low);
    h << ',';
    write_field(h, e.objective.ci_high);
    for (const auto& c : e.constraints) {
      h << ',';
      write_field(h, c.mean);
    }
    h << ',' << (e.feasible ? 1 : 0) << ',' << num(history[*best_so_far].value) << '\n';
  }
  std::ostringstream runs;
  runs << "evaluation";
  for (const auto& name : p.parameters) runs << ',' << name;
  runs << ",seed";
  for (const auto& f : figure_names) runs << ',' << f;
  runs << '\n';
  for (const auto& r : run_rows) runs << r << '\n';
  for (const auto& [name, text] : {std::pair{"history.csv", h.str()}, std::pair{"runs.csv", runs.str()}}) {
    std::ofstream f(dir / name);
    f << text;
    if (!f) throw config_error("out: could not write " + (dir / name).string());
  }
  const bool gnuplot = gnuplot_available();
  const std::string ylabel = p.objective + (p.per_shot_mass ? " per kg" : "") + " (mean over " +
                             std::to_string(p.seeds.size()) + " seeds)";
  const std::string bars = p.seeds.size() > 1 ? "yerrorbars" : "points";
  const std::string cols = p.seeds.size() > 1 ? std::to_string(n + 2) + ":" + std::to_string(n + 3) + ":" + std::to_string(n + 4)
                                              : std::to_string(n + 2);
  const std::string best_col = std::to_string(n + 5 + p.constraints.size() + 1);
  write_and_run_gnuplot(dir, "history",
                        gnuplot_png_terminal("history.png") + "set title 'peen_optimise: " +
                            algorithm + "'\nset xlabel 'evaluation'\nset ylabel '" + ylabel +
                            "'\nset grid\nset key bottom right\nplot 'history.csv' skip 1 using 1:" + cols +
                            " with " + bars + " pt 7 title 'evaluation (95 % CI)', '' skip 1 using 1:" +
                            best_col + " with steps lw 2 title 'best so far'\n",
                        gnuplot);
  for (std::size_t i = 0; i < n; ++i)
    write_and_run_gnuplot(dir, "objective_vs_" + p.parameters[i],
                          gnuplot_png_terminal("objective_vs_" + p.parameters[i] + ".png") +
                              "set title 'evaluations (labels: order), best at " + p.parameters[i] + " = " +
                              num(history[*best].x[i]) + "'\nset xlabel '" + p.parameters[i] + "'\nset ylabel '" +
                              ylabel + "'\nset grid\nset key bottom right\nplot 'history.csv' skip 1 using " +
                              std::to_string(i + 2) + ":" + cols + " with " + bars +
                              " pt 7 title 'evaluation (95 % CI)', '' skip 1 using " + std::to_string(i + 2) + ":" +
                              std::to_string(n + 2) + ":1 with labels offset 1,1 notitle\n",
                          gnuplot);

  const Evaluation& b = history[*best];
  std::cout << "peen_optimise: " << history.size() << " evaluations (" << algorithm
            << ", NLopt result " << result << "); best";
  for (std::size_t i = 0; i < n; ++i) std::cout << ' ' << p.parameters[i] << " = " << num(b.x[i]);
  std::cout << ": " << p.objective << (p.per_shot_mass ? " per kg" : "") << " = " << b.value;
  if (b.objective.ci_high) std::cout << " ± " << *b.objective.ci_high - *b.objective.mean << " (95 % CI)";
  std::cout << (b.feasible ? "" : " (no feasible point found)") << "; start " << history.front().value
            << "\npeen_optimise: wrote " << (dir / "history.csv").string() << ", runs.csv"
            << (gnuplot ? ", history.png, objective_vs_*.png" : "") << '\n';
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  MpiSession mpi(argc, argv);
  // config_error, peendem::invalid_argument, nlopt, I/O: one line, exit code 2.
  return exit_code_of("peen_optimise", [&] { return run(argc, argv, mpi); }, mpi.root());
}
