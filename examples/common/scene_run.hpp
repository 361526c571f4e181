// examples/common/scene_run.hpp: one run of the shot-peening scene (scene_options.hpp) with
// the observers shot_peening reports, the figures it yields, and the JSON summary object of
// `shot_peening --json`. Shared by shot_peening, peen_study and peen_optimise, so a study row
// and a `shot_peening --json` line come from the same code path. SI units.
//
// Coverage is measured on the nozzle's footprint on the top face (the ellipse's bounding
// rectangle, clipped to the face), dents of the Hertz contact radius at each impact's peak force,
// when the run reports it (shot_peening --out, the studies); the impact log is kept for --plots.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "peendem/io/coverage.hpp"
#include "peendem/observe/impact_csv_stream.hpp"
#include "peendem/observe/impact_log.hpp"
#include "peendem/observe/stability_guard.hpp"
#include "peendem/observe/speed_windows.hpp"
#include "peendem/observe/statistics.hpp"
#include "scene_options.hpp"

namespace peendem_examples {

/// What one scene run yields (the JSON summary's figures, plus the files --out/--plots write).
struct SceneResults {
  std::size_t shots_emitted = 0, shot_target = 0, shot_shot = 0;
  std::size_t resolved_target_impacts = 0, aborted_resolved_contacts = 0;
  double energy_target = 0, energy_shot = 0, mean_speed = 0, mean_normal_speed = 0;
  double retained_fraction = 0, simulated_seconds = 0, wall_seconds = 0;
  std::uint64_t particle_steps = 0, steps = 0;
  std::optional<std::size_t> steady_state;
  std::string coverage_csv, coverage_map_csv;  // (impacts.csv is streamed: OutImpactStream)
  std::string coverage_plot_matrix;  ///< the map max-pooled to <= 300 pixels a side (gnuplot)
  double plot_u_min = 0, plot_v_min = 0, plot_pixel = 0;
  double final_coverage = 0;
  /// (time, impacts, covered fraction) after each impact, for times to a coverage fraction.
  std::vector<peendem::CoverageHistory<double>::Row> coverage_rows;
  std::vector<double> impact_speeds;  ///< v_imp in impact order (with plots)
};

/// The coverage area: the bounding rectangle of the nozzle's footprint on the face (an ellipse
/// of semi-axes r_n / sin(angle) along the travel direction x and r_n across), clipped to the face.
struct Footprint {
  double along, across, cell;
};
inline Footprint footprint(const Config& c) {
  const double r = 0.5 * c.nozzle_diameter;
  // Cell ~1/10 of a dent radius at 100 m/s: 10 um for the paper's 0.58 mm shot, in proportion
  // to the shot diameter (the Hertz dent radius is), at least 5 um (the map's memory).
  const double cell = std::max(5e-6, 10e-6 * (c.shot_diameter / 0.58e-3));
  return {std::min(15e-3, r / std::sin(c.angle * std::numbers::pi / 180.0)), std::min(15e-3, r), cell};
}
inline peendem::CoverageMap<double> footprint_map(const Config& c) {
  const Footprint f = footprint(c);
  return peendem::CoverageMap<double>(-f.along, f.along, -f.across, f.across, f.cell);
}

/// The dent counts max-pooled over k x k cells, k such that no side exceeds 300 pixels (a
/// full-resolution image of ~10^6 cells takes gnuplot tens of seconds), as a gnuplot matrix:
/// one line per pixel row (v), blank-separated counts.
inline std::string pooled_matrix(const peendem::CoverageMap<double>& map, std::size_t& k) {
  k = std::max<std::size_t>(1, (std::max(map.cells_u(), map.cells_v()) + 299) / 300);
  const std::size_t nu = (map.cells_u() + k - 1) / k, nv = (map.cells_v() + k - 1) / k;
  std::vector<std::uint32_t> pooled(nu * nv, 0);
  for (std::size_t j = 0; j < map.cells_v(); ++j)
    for (std::size_t i = 0; i < map.cells_u(); ++i) {
      std::uint32_t& p = pooled[(j / k) * nu + i / k];
      p = std::max(p, map.counts()[j * map.cells_u() + i]);
    }
  std::ostringstream out;
  for (std::size_t j = 0; j < nv; ++j)
    for (std::size_t i = 0; i < nu; ++i) out << pooled[j * nu + i] << (i + 1 == nu ? '\n' : ' ');
  return out.str();
}

/// With --out DIR: the impact log streamed to DIR/impacts.csv while the scene runs, flushed
/// every 64 impacts and when a guard stops the run, so a killed or stopped run leaves a
/// complete, parseable log up to its last flush (observe/impact_csv_stream.hpp); the same bytes
/// as ImpactLog::write_csv at the end. Without --out: nothing.
class OutImpactStream {
public:
  explicit OutImpactStream(const std::string& out) {
    if (out.empty()) return;
    std::filesystem::create_directories(out);
    stream_.emplace(std::filesystem::path(out) / "impacts.csv");
  }
  void on_target_impact(const peendem::TargetImpact<double>& impact) {
    if (stream_) stream_->on_target_impact(impact);
  }
  void flush() {
    if (stream_) stream_->flush();
  }

private:
  std::optional<peendem::ImpactCsvStream<double>> stream_;
};

/// An impact observer kept only when a run reports what it measures (the coverage with --out
/// or in a study, the impact log with --plots); absent, it costs one test an impact.
template <class Observer>
class WhenAsked {
public:
  WhenAsked() = default;
  explicit WhenAsked(Observer o) : o_(std::move(o)) {}
  void on_target_impact(const peendem::TargetImpact<double>& impact) {
    if (o_) o_->on_target_impact(impact);
  }
  [[nodiscard]] const Observer* get() const noexcept { return o_ ? &*o_ : nullptr; }

private:
  std::optional<Observer> o_;
};
template <class Observer>
WhenAsked<Observer> when_asked(bool asked, auto&& make) {
  return asked ? WhenAsked<Observer>(make()) : WhenAsked<Observer>{};
}

/// Runs the scene with the given restitution model and pair source. `plots` keeps what the
/// plots need, `coverage` measures the coverage (both are left out otherwise: the JSON
/// summary does not report them); `progress` shows the terminal progress line (only when
/// stderr is a terminal).
template <class Restitution, class Pairs>
SceneResults run_scene(const Config& c, const Scene& scene, Restitution restitution, Pairs pairs,
                       bool plots, bool progress = true, bool coverage = true) {
  using namespace peendem;
  using Coverage = WhenAsked<CoverageHistory<double>>;
  using Log = WhenAsked<ImpactLog<double>>;
  // The impact records (impacts.csv, the plots' log) carry the spot counts; without them a
  // fixed CoR needs none.
  auto settings = scene.settings;
  settings.record_spot_counts = plots || !c.out.empty();
  Simulation sim(settings, HertzMindlinExact{}, std::move(restitution), std::move(pairs),
                 CircularNozzle<double>(scene.nozzle),
                 when_asked<ImpactLog<double>>(plots, [] { return ImpactLog<double>{}; }),
                 CollisionCounter{}, EnergyDissipation<double>{},
                 ImpactSpeedStatistics<double>(c.velocity), ImpactSpeedWindows<double>(c.velocity),
                 when_asked<CoverageHistory<double>>(coverage || plots, [&] {
                   return CoverageHistory<double>(footprint_map(c), shot_target_pair(scene));
                 }),
                 OutImpactStream(c.out), DefaultStabilityGuard<double>{});
  TerminalProgress terminal(c.shots, [](const auto& s) {
    return s.template observer<CollisionCounter>().shot_target;
  });
  const auto start = std::chrono::steady_clock::now();
  if (progress) {
    sim.run({}, terminal);
    terminal.finish();
  } else {
    sim.run({});
  }
  SceneResults r;
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto& counts = sim.template observer<CollisionCounter>();
  const auto& energy = sim.template observer<EnergyDissipation<double>>();
  const auto& speeds = sim.template observer<ImpactSpeedStatistics<double>>();
  const CoverageHistory<double>* measured = sim.template observer<Coverage>().get();
  r.shots_emitted = sim.shots_emitted();
  r.shot_target = counts.shot_target;
  r.shot_shot = counts.shot_shot;
  r.resolved_target_impacts = sim.resolved_target_impacts();
  r.aborted_resolved_contacts = sim.aborted_resolved_contacts();
  r.energy_target = energy.shot_target;
  r.energy_shot = energy.shot_shot;
  r.mean_speed = speeds.mean_impact_speed();
  r.mean_normal_speed = speeds.mean_normal_impact_speed();
  r.retained_fraction = speeds.retained_speed_fraction();
  r.steady_state = sim.template observer<ImpactSpeedWindows<double>>().steady_state_impact_number();
  r.simulated_seconds = sim.time();
  r.particle_steps = sim.particle_steps();
  r.steps = sim.steps();
  if (measured) {
    r.final_coverage = measured->map().covered_fraction();
    r.coverage_rows = measured->rows();
    if (!c.out.empty()) {
      std::ostringstream cov, map;
      measured->write_csv(cov);
      measured->map().write_map_csv(map);
      r.coverage_csv = cov.str(), r.coverage_map_csv = map.str();
    }
  }
  if (plots) {
    std::size_t k = 1;
    r.coverage_plot_matrix = pooled_matrix(measured->map(), k);
    const Footprint f = footprint(c);
    r.plot_u_min = -f.along, r.plot_v_min = -f.across, r.plot_pixel = double(k) * f.cell;
    for (const auto& m : sim.template observer<Log>().get()->records())
      r.impact_speeds.push_back(m.impact_speed);
  }
  return r;
}

/// Runs the scene with the restitution model and pair source the config names.
inline SceneResults run_configured_scene(const Config& c, const Scene& scene, bool plots,
                                         bool progress = true, bool coverage = true) {
  return with_scene_policies(c, scene, [&](auto restitution, auto pairs) {
    return run_scene(c, scene, std::move(restitution), std::move(pairs), plots, progress,
                     coverage);
  });
}

/// The JSON object `shot_peening --json` prints (and writes as summary.json).
inline nlohmann::json summary_json(const Config& c, const Scene& scene, const SceneResults& r) {
  nlohmann::json j;
  j["shots_emitted"] = r.shots_emitted;
  j["shot_target_collisions"] = r.shot_target;
  j["shot_shot_collisions"] = r.shot_shot;
  // Shot-target contacts integrated from the touch (--resolved-steps), and those handed back to
  // dt-sampling because another shot came within reach.
  j["resolved_target_impacts"] = r.resolved_target_impacts;
  j["aborted_resolved_contacts"] = r.aborted_resolved_contacts;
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
  j["settings"] = settings_json(c, scene);
  return j;
}

}  // namespace peendem_examples
