// peen_study: a parameter study of the shot-peening scene (shot_peening's scene and figures)
// over a grid of settings and replicate seeds, serial or across MPI ranks.
//
//   peen_study STUDY.toml [--out DIR] [--seeds N] [--shots N] [--compare-paper] [--no-plots]
//   mpirun -np 4 peen_study STUDY.toml ...      (when built with MPI; same files)
//
// The study file: examples/common/study_runs.hpp. Writes, in DIR (default [study] out, else
// "peen_study_out"):
//   runs.csv     one row per run: run, point, every key that defines the run, seed, then every
//                summary figure of `shot_peening --json` (without wall_seconds) and the derived
//                figures (study_runs.hpp run_record); rows in run order (points in grid order,
//                seeds innermost), identical for any rank count
//   summary.csv  one row per point: the keys, seeds, then per figure mean, ci95_low, ci95_high
//                (Student t, 95 %, over the seeds where the figure has a value)
//   timing.csv   run, rank, wall_seconds (the one file that differs from run to run)
//   plots/       per swept axis with >= 2 values, one PNG per figure against it (mean and CI;
//                one line per combination of the other axes), scripts and data (gnuplot)
//   paper_comparison.md  with --compare-paper: our figures beside the paper's ([study] paper)
// Progress on stderr, one line per finished run.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "compare_paper.hpp"
#include "exit_code.hpp"
#include "gnuplot.hpp"
#include "mpi_batch.hpp"
#include "study_runs.hpp"

namespace {

using namespace peendem_examples;
namespace fs = std::filesystem;

const char* axis_unit(const std::string& key) {
  if (key == "velocity") return " (m/s)";
  if (key == "angle") return " (deg)";
  if (key == "distance" || key == "nozzle_diameter" || key == "shot_diameter" || key == "influence_radius")
    return " (m)";
  if (key == "mass_flow") return " (kg/min)";
  return "";
}

void write_csv_file(const fs::path& file, const std::string& text) {
  std::ofstream out(file);
  out << text;
  if (!out) throw config_error("out: could not write " + file.string());
}

/// plots/vs_<axis>.csv (one block per combination of the other axes, rows by x) and one PNG
/// per figure. Returns the PNGs made.
std::size_t write_plots(const StudySpec& spec, const std::vector<std::string>& figures,
                        const std::vector<std::vector<SeedStatistics>>& stats, const fs::path& dir) {
  fs::create_directories(dir);
  const bool run = gnuplot_available();
  if (!run)
    std::cerr << "peen_study: gnuplot not found: writing the plot scripts and data to "
              << dir.string() << " without PNGs\n";
  std::size_t made = 0;
  const std::size_t axes = spec.axes.size();
  std::vector<std::size_t> stride(axes, 1);
  for (std::size_t k = axes; k-- > 1;) stride[k - 1] = stride[k] * spec.axes[k].values.size();
  const std::size_t points = stats.size();
  for (std::size_t a = 0; a < axes; ++a) {
    const SweepAxis& axis = spec.axes[a];
    if (axis.values.size() < 2) continue;
    const bool categorical = axis.key == "restitution";
    // Series: points sharing the other axes' values, keyed by the point with index 0 on a.
    std::map<std::size_t, std::vector<std::size_t>> series;
    for (std::size_t p = 0; p < points; ++p)
      series[p - ((p / stride[a]) % axis.values.size()) * stride[a]].push_back(p);
    std::ostringstream data;
    data << "# x";
    for (const auto& f : figures) data << ',' << f << "_mean," << f << "_ci95_low," << f << "_ci95_high";
    data << '\n';
    std::vector<std::string> titles;
    for (auto& [first, members] : series) {
      std::string title;
      for (std::size_t k = 0; k < axes; ++k)
        if (k != a && spec.axes[k].values.size() > 1)
          title += (title.empty() ? "" : ", ") + spec.axes[k].key + " " +
                   detail::axis_text(spec.axes[k].values[(first / stride[k]) % spec.axes[k].values.size()]);
      titles.push_back(title);
      std::vector<std::pair<double, std::size_t>> rows;
      for (const std::size_t p : members) {
        const std::size_t i = (p / stride[a]) % axis.values.size();
        const AxisValue& v = axis.values[i];
        rows.emplace_back(categorical ? double(i)
                          : std::holds_alternative<double>(v) ? std::get<double>(v)
                                                              : double(std::get<std::int64_t>(v)),
                          p);
      }
      std::sort(rows.begin(), rows.end());
      for (const auto& [x, p] : rows) {
        peendem::detail::write_number(data, x);
        for (const SeedStatistics& s : stats[p]) {
          data << ',';
          write_field(data, s.mean);
          data << ',';
          write_field(data, s.ci_low);
          data << ',';
          write_field(data, s.ci_high);
        }
        data << '\n';
      }
      data << "\n\n";
    }
    const std::string data_file = "vs_" + axis.key + ".csv";
    write_csv_file(dir / data_file, data.str());
    std::string xtics;
    if (categorical) {
      xtics = "set xtics (";
      for (std::size_t i = 0; i < axis.values.size(); ++i)
        xtics += (i ? ", '" : "'") + detail::axis_text(axis.values[i]) + "' " + std::to_string(i);
      xtics += ")\nset xrange [-0.5:" + std::to_string(axis.values.size()) + "-0.5]\n";
    }
    std::string array = "array T[" + std::to_string(titles.size()) + "] = [";
    for (std::size_t i = 0; i < titles.size(); ++i) array += (i ? ", '" : "'") + titles[i] + "'";
    array += "]\n";
    const bool with_ci = spec.seeds.size() >= 2;
    for (std::size_t f = 0; f < figures.size(); ++f) {
      const std::string name = figures[f] + "_vs_" + axis.key;
      const std::string col = std::to_string(2 + 3 * f);
      const std::string using_ =
          with_ci ? "1:" + col + ":" + std::to_string(3 + 3 * f) + ":" + std::to_string(4 + 3 * f) +
                        " with yerrorlines"
                  : "1:" + col + " with linespoints";
      const std::string script =
          gnuplot_png_terminal(name + ".png") + "set title '" + figures[f] + " against " + axis.key +
          (with_ci ? " (mean and 95 % CI over " + std::to_string(spec.seeds.size()) + " seeds)'\n"
                   : " (one seed)'\n") +
          "set xlabel '" + axis.key + axis_unit(axis.key) + "'\nset ylabel '" + figures[f] +
          "'\nset key outside bottom center horizontal\nset grid\n" + xtics + array +
          "plot for [i=1:" + std::to_string(titles.size()) + "] '" + data_file + "' index (i-1) using " +
          using_ + " lw 2 pt 7 " + (titles.size() > 1 ? "title T[i]" : "notitle") + "\n";
      if (write_and_run_gnuplot(dir, name, script, run)) ++made;
    }
  }
  return made;
}

int run(int argc, char** argv, const MpiSession& mpi) {
  CLI::App app{"Parameter study of the shot-peening scene (grid x seeds; serial or MPI)"};
  std::string study_file, out;
  std::int64_t seeds = 0, shots = 0;
  bool compare = false, no_plots = false;
  app.add_option("study", study_file, "study TOML file (scene keys, [sweep], [study])")->required();
  app.add_option("--out", out, "output directory (default: [study] out, else peen_study_out)");
  app.add_option("--seeds", seeds, "use seeds 1..N instead of the file's");
  app.add_option("--shots", shots, "shots per run instead of the file's");
  app.add_flag("--compare-paper", compare, "write paper_comparison.md ([study] paper)");
  app.add_flag("--no-plots", no_plots, "no gnuplot plots");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return mpi.root() ? app.exit(e) : 0;
  }
  StudySpec spec = read_study(study_file);
  if (seeds != 0) {
    peendem::require_in("--seeds", seeds, std::int64_t(1), peendem::bound::closed, std::int64_t(100000),
                        peendem::bound::closed);
    spec.seeds.clear();
    for (std::int64_t s = 1; s <= seeds; ++s) spec.seeds.push_back(s);
  }
  if (shots != 0) spec.base.config.shots = shots;
  if (compare && spec.paper.empty())
    throw config_error("compare-paper: the study file names no [study] paper");
  const fs::path dir = !out.empty() ? fs::path(out) : fs::path(spec.out.empty() ? "peen_study_out" : spec.out);
  const std::vector<RunSettings> points = study_points(spec);
  const std::size_t n_seeds = spec.seeds.size(), count = points.size() * n_seeds;
  if (mpi.root())
    std::cerr << "peen_study: " << points.size() << " points x " << n_seeds << " seeds = " << count
              << " runs of " << spec.base.config.shots << " shots on " << mpi.size()
              << (mpi.size() == 1 ? " process\n" : " MPI ranks\n");

  const auto start = std::chrono::steady_clock::now();
  std::size_t done = 0;
  const std::size_t mine = (count + std::size_t(mpi.size()) - 1 - std::size_t(mpi.rank())) / std::size_t(mpi.size());
  const std::vector<std::string> texts = run_batch(mpi, count, [&](std::size_t i) {
    const RunSettings& p = points[i / n_seeds];
    const std::int64_t seed = spec.seeds[i % n_seeds];
    const RunRecord record = run_record(p, seed, spec.coverage_target);
    ++done;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::string label;
    for (const SweepAxis& a : spec.axes) {
      const auto values = parameter_values(p);
      const auto cols = parameter_columns();
      const auto at = std::find(cols.begin(), cols.end(), a.key) - cols.begin();
      label += a.key + " " + values[std::size_t(at)] + ", ";
    }
    std::fprintf(stderr, "peen_study:%s run %zu/%zu (%sseed %lld) %.1f s, %zu/%zu here, ~%.0f s left\n",
                 mpi.size() > 1 ? (" [rank " + std::to_string(mpi.rank()) + "]").c_str() : "", i + 1,
                 count, label.c_str(), static_cast<long long>(seed), record.wall_seconds, done, mine,
                 wall / double(done) * double(mine - done));
    return record.serialise();
  });
  if (!mpi.root()) return 0;

  std::vector<RunRecord> records;
  for (const std::string& t : texts) records.push_back(RunRecord::parse(t));
  std::vector<std::string> figures;
  for (const auto& [name, value] : records.front().figures) figures.push_back(name);
  const std::vector<std::string> columns = parameter_columns();

  std::ostringstream runs, summary, timing;
  runs << "run,point";
  summary << "point";
  for (const auto& c : columns) runs << ',' << c, summary << ',' << c;
  runs << ",seed";
  summary << ",seeds";
  for (const auto& f : figures) {
    runs << ',' << f;
    summary << ',' << f << "_mean," << f << "_ci95_low," << f << "_ci95_high";
  }
  runs << '\n', summary << '\n';
  timing << "run,rank,wall_seconds\n";
  std::vector<std::vector<SeedStatistics>> stats(points.size());
  for (std::size_t p = 0; p < points.size(); ++p) {
    const std::vector<std::string> values = parameter_values(points[p]);
    for (std::size_t s = 0; s < n_seeds; ++s) {
      const std::size_t i = p * n_seeds + s;
      runs << i << ',' << p;
      for (const auto& v : values) runs << ',' << v;
      runs << ',' << spec.seeds[s];
      for (const auto& [name, value] : records[i].figures) {
        runs << ',';
        write_field(runs, value);
      }
      runs << '\n';
      timing << i << ',' << i % std::size_t(mpi.size()) << ',';
      peendem::detail::write_number(timing, records[i].wall_seconds);
      timing << '\n';
    }
    summary << p;
    for (const auto& v : values) summary << ',' << v;
    summary << ',' << n_seeds;
    for (const std::string& f : figures) {
      std::vector<std::optional<double>> values_f;
      for (std::size_t s = 0; s < n_seeds; ++s) values_f.push_back(records[p * n_seeds + s].get(f));
      const SeedStatistics st = seed_statistics(values_f);
      stats[p].push_back(st);
      summary << ',';
      write_field(summary, st.mean);
      summary << ',';
      write_field(summary, st.ci_low);
      summary << ',';
      write_field(summary, st.ci_high);
    }
    summary << '\n';
  }
  fs::create_directories(dir);
  write_csv_file(dir / "runs.csv", runs.str());
  write_csv_file(dir / "summary.csv", summary.str());
  write_csv_file(dir / "timing.csv", timing.str());
  std::cerr << "peen_study: wrote " << (dir / "runs.csv").string() << ", summary.csv, timing.csv ("
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()
            << " s)\n";
  if (spec.plots && !no_plots) {
    const std::size_t made = write_plots(spec, figures, stats, dir / "plots");
    if (made) std::cerr << "peen_study: wrote " << made << " PNGs to " << (dir / "plots").string() << '\n';
  }
  if (compare) {
    const std::string table = paper_comparison(spec, points, figures, stats);
    write_csv_file(dir / "paper_comparison.md", table);
    std::cout << table;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  MpiSession mpi(argc, argv);
  // Every rank fails together (bad input is bad on all; a failed run is rethrown on all).
  return exit_code_of("peen_study", [&] { return run(argc, argv, mpi); }, mpi.root());
}
