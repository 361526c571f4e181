// Tests of observe/: the impact log's CSV, the counters, the speed statistics against brute
// force, and the windowed steady-state detection on synthetic impact streams.
#include <doctest/doctest.h>

#include <cstdlib>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "peendem/observe/impact_log.hpp"
#include "peendem/observe/speed_windows.hpp"
#include "peendem/observe/statistics.hpp"

using namespace peendem;

namespace {
TargetImpact<double> impact(double speed, double normal_speed, double loss = 0) {
  TargetImpact<double> r;
  r.impact_speed = speed;
  r.normal_speed = normal_speed;
  r.energy_loss = loss;
  return r;
}
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream in(line);
  for (std::string cell; std::getline(in, cell, ',');) out.push_back(cell);
  return out;
}
}  // namespace

TEST_CASE("impact log: a header line, one row per impact, numbers that read back exactly") {
  ImpactLog<double> log;
  auto r = impact(0.1 + 0.2, 1.0 / 3.0, 1e-300);
  r.shot_id = 42;
  r.spot_count = 7;
  r.point = Eigen::Vector3d(-1.5e-3, 2.0, 0);
  log.on_target_impact(r);
  log.on_target_impact(impact(100, 100));
  std::ostringstream out;
  log.write_csv(out);
  std::stringstream in(out.str());
  std::string header, row, second, extra;
  std::getline(in, header);
  std::getline(in, row);
  std::getline(in, second);
  CHECK(!std::getline(in, extra));
  CHECK(header == ImpactLog<double>::csv_header());
  const auto names = split(header), cells = split(row);
  REQUIRE(names.size() == cells.size());
  const auto column = [&](const std::string& name) {
    for (std::size_t k = 0; k < names.size(); ++k)
      if (names[k] == name) return cells[k];
    FAIL("no column " << name);
    return std::string();
  };
  CHECK(column("shot_id") == "42");
  CHECK(column("spot_count") == "7");
  CHECK(std::strtod(column("impact_speed_m_s").c_str(), nullptr) == 0.1 + 0.2);
  CHECK(std::strtod(column("normal_speed_m_s").c_str(), nullptr) == 1.0 / 3.0);
  CHECK(std::strtod(column("energy_loss_J").c_str(), nullptr) == 1e-300);
  CHECK(std::strtod(column("x_m").c_str(), nullptr) == -1.5e-3);
}

TEST_CASE("counters and statistics equal brute-force sums over the events") {
  std::mt19937_64 engine(3);
  std::uniform_real_distribution<double> u(0, 1);
  CollisionCounter counts;
  EnergyDissipation<double> energy;
  ImpactSpeedStatistics<double> stats(100.0);
  double sum = 0, sum_n = 0, loss = 0, shot_loss = 0;
  std::size_t retained = 0;
  const std::size_t n = 1000;
  for (std::size_t k = 0; k < n; ++k) {
    const double v = 110 * u(engine), vn = v * u(engine), e = u(engine);
    const auto r = impact(v, vn, e);
    counts.on_target_impact(r);
    energy.on_target_impact(r);
    stats.on_target_impact(r);
    sum += v, sum_n += vn, loss += e, retained += v >= 90.0;
    if (k % 3 == 0) {
      ShotCollision<double> c;
      c.energy_loss = 2 * e;
      counts.on_shot_collision(c);
      energy.on_shot_collision(c);
      shot_loss += 2 * e;
    }
  }
  CHECK(counts.shot_target == n);
  CHECK(counts.shot_shot == (n + 2) / 3);
  CHECK(energy.shot_target == doctest::Approx(loss).epsilon(1e-12).scale(0));
  CHECK(energy.shot_shot == doctest::Approx(shot_loss).epsilon(1e-12).scale(0));
  CHECK(stats.impacts() == n);
  CHECK(stats.mean_impact_speed() == doctest::Approx(sum / n).epsilon(1e-12).scale(0));
  CHECK(stats.mean_normal_impact_speed() == doctest::Approx(sum_n / n).epsilon(1e-12).scale(0));
  CHECK(stats.retained_speed_fraction() == double(retained) / n);
  CHECK_THROWS_AS(ImpactSpeedStatistics<double>(0.0), peendem::invalid_argument);
}

TEST_CASE("speed windows: histograms, and the steady state where the window mean stops moving") {
  // Window means 0.5, 0.6, 0.7, 0.8, then 0.8 for ever (window = 10): windows 4 and 5 each
  // match the one before, so the steady state is found at window 5 and began at the end of
  // window 3, impact 40.
  ImpactSpeedWindows<double> w(100.0, 10, 11, 1.1, 0.02, 2);
  const double means[] = {0.5, 0.6, 0.7, 0.8, 0.8, 0.8, 0.8};
  std::size_t window = 0;
  for (double m : means) {
    for (int k = 0; k < 10; ++k) w.on_target_impact(impact(100 * (m + (k % 2 ? 0.01 : -0.01)), 0));
    ++window;
    if (window < 6) CHECK(!w.steady_state_impact_number());
  }
  REQUIRE(w.windows().size() == 7);
  CHECK(w.windows()[1].mean_ratio == doctest::Approx(0.6).epsilon(1e-12).scale(0));
  // 0.59 and 0.61 fall in bin floor(r / 0.1).
  CHECK(w.windows()[1].histogram[5] == 5);
  CHECK(w.windows()[1].histogram[6] == 5);
  REQUIRE(w.steady_state_impact_number());
  CHECK(*w.steady_state_impact_number() == 40);
  // Ratios above the histogram's top go to the last bin.
  ImpactSpeedWindows<double> fast(10.0, 2);
  fast.on_target_impact(impact(50, 0));
  fast.on_target_impact(impact(5, 0));
  CHECK(fast.windows()[0].histogram[10] == 1);
  CHECK(fast.windows()[0].histogram[5] == 1);
}
