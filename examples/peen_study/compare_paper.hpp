// peen_study --compare-paper: our seed means (with 95 % CI half-widths) beside the paper's
// figures (Murugaratnam & Utili; ../shared/reference/paper-shot-peening-dem.md), as a markdown
// table, for the study named by [study] paper. Where the paper gives a trend and no number
// (Figures 5, 6, 8), the paper column states the trend and the table's last line says whether
// ours has it.
#pragma once

#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "study_runs.hpp"

namespace peendem_examples {

namespace compare_detail {

/// "mean ± half" with the half-width to two significant digits; the mean alone without a CI.
inline std::string pm(const SeedStatistics& s, double scale = 1.0) {
  if (!s.mean) return "—";
  char text[96];
  const double mean = *s.mean * scale;
  if (!s.ci_high) {
    std::snprintf(text, sizeof text, "%.4g", mean);
    return text;
  }
  const double half = (*s.ci_high - *s.mean) * scale;
  const int decimals = half > 0 ? std::max(0, 1 - int(std::floor(std::log10(half)))) : 3;
  std::snprintf(text, sizeof text, "%.*f ± %.*f", decimals, mean, decimals, half);
  return text;
}

inline std::string num(double v, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, v);
  return text;
}

}  // namespace compare_detail

inline std::string paper_comparison(const StudySpec& spec, const std::vector<RunSettings>& points,
                                    const std::vector<std::string>& figures,
                                    const std::vector<std::vector<SeedStatistics>>& stats) {
  using namespace compare_detail;
  const auto stat = [&](std::size_t p, const std::string& figure) -> const SeedStatistics& {
    for (std::size_t f = 0; f < figures.size(); ++f)
      if (figures[f] == figure) return stats[p][f];
    throw std::out_of_range("no figure " + figure);
  };
  const auto mean = [&](std::size_t p, const std::string& figure) {
    return stat(p, figure).mean.value_or(std::nan(""));
  };
  const Config& base = spec.base.config;
  std::ostringstream out;
  out << "Seeds " << spec.seeds.size() << " (";
  for (std::size_t i = 0; i < spec.seeds.size(); ++i) out << (i ? ", " : "") << spec.seeds[i];
  out << "), " << base.shots << " shots per run; ours: mean ± 95 % CI half-width over the seeds.\n\n";

  if (spec.paper == "angle") {
    const std::map<double, std::string> retained{{35, "74"}, {45, "72"}, {62.5, "66"},
                                                 {67.5, "64"}, {75, "60"}, {90, "50"}};
    const std::map<double, std::string> normal{{62.5, "62.83 (highest)"}, {67.5, "62.33"}};
    out << "| angle (deg) | impacts at >= 0.9 v_i, ours (%) | paper (%) | mean v_n / v_i, ours (%) "
           "| paper (%) | mean v_imp, ours (m/s) | mean v_n, ours (m/s) |\n|---|---|---|---|---|---|---|\n";
    std::size_t best = 0;
    for (std::size_t p = 0; p < points.size(); ++p) {
      const double a = points[p].config.angle;
      const double v = points[p].config.velocity;
      out << "| " << a << " | " << pm(stat(p, "fraction_impacts_ge_90pct_vi"), 100) << " | "
          << (retained.count(a) ? retained.at(a) : "—") << " | "
          << pm(stat(p, "mean_normal_impact_velocity_m_s"), 100 / v) << " | "
          << (normal.count(a) ? normal.at(a) : "—") << " | " << pm(stat(p, "mean_impact_velocity_m_s"))
          << " | " << pm(stat(p, "mean_normal_impact_velocity_m_s")) << " |\n";
      if (mean(p, "mean_normal_impact_velocity_m_s") > mean(best, "mean_normal_impact_velocity_m_s")) best = p;
    }
    bool falls = true;
    for (std::size_t p = 1; p < points.size(); ++p)
      falls = falls && mean(p, "fraction_impacts_ge_90pct_vi") <= mean(p - 1, "fraction_impacts_ge_90pct_vi");
    out << "\nPaper: the retained fraction falls from 35 to 90 deg; the highest mean normal impact "
           "velocity at 62.5 deg. Ours: retained fraction "
        << (falls ? "falls monotonically" : "does not fall monotonically")
        << " over the angles in order; highest mean v_n at " << points[best].config.angle << " deg.\n";
  } else if (spec.paper == "distance") {
    std::optional<std::size_t> at20;
    for (std::size_t p = 0; p < points.size(); ++p)
      if (std::abs(points[p].config.distance - 0.020) < 1e-9) at20 = p;
    out << "| distance (mm) | shot-target collisions, ours | ours / ours at 20 mm | shot-shot collisions, "
           "ours | paper (Fig. 5) |\n|---|---|---|---|---|\n";
    double lo = 1e300, hi = -1e300;
    for (std::size_t p = 0; p < points.size(); ++p) {
      const double d = points[p].config.distance;
      const double st = mean(p, "shot_target_collisions");
      out << "| " << num(d * 1e3, 1) << " | " << pm(stat(p, "shot_target_collisions")) << " | "
          << (at20 ? num(st / mean(*at20, "shot_target_collisions"), 3) : "—") << " | "
          << pm(stat(p, "shot_shot_collisions")) << " | "
          << (d >= 0.020 - 1e-9 ? "almost constant for d >= 20 mm" : "(no value given)") << " |\n";
      if (d >= 0.020 - 1e-9) lo = std::min(lo, st), hi = std::max(hi, st);
    }
    if (hi >= lo)
      out << "\nPaper: shot-target collisions almost constant for d >= 20 mm (Figure 5, no values "
             "given). Ours for d >= 20 mm: from "
          << num(lo, 0) << " to " << num(hi, 0) << " (spread " << num(100 * (hi - lo) / lo, 1)
          << " % of the smallest).\n";
  } else if (spec.paper == "velocity") {
    out << "| v_i (m/s) | shot-shot collisions, ours | shot-target collisions, ours | mean v_imp / v_i, ours "
           "(%) | paper (Fig. 6) |\n|---|---|---|---|---|\n";
    for (std::size_t p = 0; p < points.size(); ++p) {
      const double v = points[p].config.velocity;
      out << "| " << v << " | " << pm(stat(p, "shot_shot_collisions")) << " | "
          << pm(stat(p, "shot_target_collisions")) << " | " << pm(stat(p, "mean_impact_velocity_m_s"), 100 / v)
          << " | both counts increase as v_i falls (no values given) |\n";
    }
    std::size_t slow = 0, fast = 0;
    for (std::size_t p = 0; p < points.size(); ++p) {
      if (points[p].config.velocity < points[slow].config.velocity) slow = p;
      if (points[p].config.velocity > points[fast].config.velocity) fast = p;
    }
    const auto dir = [&](const std::string& f) {
      return mean(slow, f) > mean(fast, f) ? std::string("more") : std::string("not more");
    };
    out << "\nOurs at " << points[slow].config.velocity << " m/s against " << points[fast].config.velocity
        << " m/s: " << dir("shot_shot_collisions") << " shot-shot and " << dir("shot_target_collisions")
        << " shot-target collisions.\n";
  } else if (spec.paper == "table2") {
    std::optional<std::size_t> fixed, table;
    for (std::size_t p = 0; p < points.size(); ++p) {
      if (points[p].config.restitution == "fixed" && !fixed) fixed = p;
      if (points[p].config.restitution == "table" && !table) table = p;
    }
    if (!fixed || !table) throw config_error("compare-paper: table2 needs restitution fixed and table");
    const struct {
      const char *label, *figure, *paper_fixed, *paper_table;
    } rows[] = {{"shot-shot collisions", "shot_shot_collisions", "6485", "5912"},
                {"shot-target collisions", "shot_target_collisions", "13959", "15615"},
                {"energy lost in shot-target collisions (J)", "energy_loss_shot_target_J", "21.99", "13.20"},
                {"mean impact velocity (m/s)", "mean_impact_velocity_m_s", "78.29", "79.36"},
                {"mean normal impact velocity (m/s)", "mean_normal_impact_velocity_m_s", "62.38", "63.73"}};
    out << "| | constant CoR " << points[*fixed].config.cor << ", ours | paper | variable CoR (table, radius "
        << points[*table].influence() * 1e3 << " mm), ours | paper | ours: variable - constant | paper |\n"
        << "|---|---|---|---|---|---|---|\n";
    for (const auto& r : rows) {
      const double diff = mean(*table, r.figure) - mean(*fixed, r.figure);
      const double paper_diff = std::stod(r.paper_table) - std::stod(r.paper_fixed);
      out << "| " << r.label << " | " << pm(stat(*fixed, r.figure)) << " | " << r.paper_fixed << " | "
          << pm(stat(*table, r.figure)) << " | " << r.paper_table << " | " << (diff >= 0 ? "+" : "")
          << num(diff, 2) << " | " << (paper_diff >= 0 ? "+" : "") << num(paper_diff, 2) << " |\n";
    }
  } else if (spec.paper == "figure8") {
    std::map<double, std::pair<std::optional<std::size_t>, std::optional<std::size_t>>> by_radius;
    for (std::size_t p = 0; p < points.size(); ++p) {
      auto& slot = by_radius[points[p].influence()];
      (points[p].config.restitution == "fixed" ? slot.first : slot.second) = p;
    }
    out << "| region of influence (mm) | energy lost shot-target, constant CoR, ours (J) | variable CoR "
           "(table), ours (J) | paper (J) |\n|---|---|---|---|\n";
    std::vector<double> variable;
    for (const auto& [radius, slot] : by_radius) {
      const bool paper_radius = std::abs(radius - 0.58e-3) < 1e-9;
      out << "| " << num(radius * 1e3, 3) << " | "
          << (slot.first ? pm(stat(*slot.first, "energy_loss_shot_target_J")) : "—") << " | "
          << (slot.second ? pm(stat(*slot.second, "energy_loss_shot_target_J")) : "—") << " | "
          << (paper_radius ? "21.99 constant, 13.20 variable (Table 2)" : "variable: decreases as the radius grows")
          << " |\n";
      if (slot.second) variable.push_back(mean(*slot.second, "energy_loss_shot_target_J"));
    }
    bool decreasing = variable.size() > 1;
    for (std::size_t i = 1; i < variable.size(); ++i) decreasing = decreasing && variable[i] <= variable[i - 1];
    out << "\nPaper (Figure 8): with the variable CoR the energy dissipated decreases as the region of "
           "influence grows. Ours: "
        << (decreasing ? "decreases monotonically" : "does not decrease monotonically")
        << " over the radii in order.\n";
  }
  return out.str();
}

}  // namespace peendem_examples
