// io/coverage.hpp: dent rasterisation against brute force, and coverage of a uniform random
// stream against Avrami's law C = 1 - exp(-pi a^2 N / A) within statistical tolerance.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "peendem/io/coverage.hpp"

using namespace peendem;

TEST_CASE("a dent covers exactly the cells whose centres it holds (brute force)") {
  CoverageMap<double> map(-1e-3, 1e-3, 0.0, 1.5e-3, 1e-5);  // 200 x 150 cells
  REQUIRE(map.cells_u() == 200);
  REQUIRE(map.cells_v() == 150);
  const double dents[][3] = {{0.1e-3, 0.7e-3, 0.2e-3}, {-0.95e-3, 0.05e-3, 0.3e-3},  // at a corner
                             {0.2e-3, 0.75e-3, 0.1e-3}, {5e-3, 5e-3, 0.1e-3}};        // off the area
  std::vector<std::uint32_t> expected(map.counts().size(), 0);
  for (const auto& d : dents) {
    map.add_dent(d[0], d[1], d[2]);
    for (std::size_t j = 0; j < 150; ++j)
      for (std::size_t i = 0; i < 200; ++i) {
        const double u = -1e-3 + (double(i) + 0.5) * 1e-5, v = (double(j) + 0.5) * 1e-5;
        expected[j * 200 + i] += std::hypot(u - d[0], v - d[1]) <= d[2];
      }
  }
  CHECK(map.counts() == expected);
  std::size_t covered = 0;
  for (std::uint32_t c : expected) covered += c > 0;
  CHECK(map.covered_fraction() == doctest::Approx(double(covered) / 30000.0));
  CHECK(map.dents() == 4);
  // The first dent alone is nearly its disc: pi r^2 / A to the raster's accuracy.
  CoverageMap<double> one(-1e-3, 1e-3, 0.0, 1.5e-3, 1e-5);
  one.add_dent(0.1e-3, 0.7e-3, 0.2e-3);
  CHECK(one.covered_fraction() ==
        doctest::Approx(std::numbers::pi * 0.04e-6 / 3e-6).epsilon(0.01).scale(0));

  std::ostringstream csv;
  one.write_map_csv(csv);
  std::istringstream lines(csv.str());
  std::string line;
  std::getline(lines, line);
  CHECK(line == "u_m,v_m,dents");
  std::size_t rows = 0, dented = 0;
  while (std::getline(lines, line)) ++rows, dented += line.back() == '1';
  CHECK(rows == 30000);
  CHECK(dented == std::size_t(std::lround(one.covered_fraction() * 30000)));

  CHECK_THROWS_AS(CoverageMap<double>(0, 0, 0, 1, 0.1), peendem::invalid_argument);
  CHECK_THROWS_AS(CoverageMap<double>(0, 1, 0, 1, 0), peendem::invalid_argument);
  CHECK_THROWS_AS(map.add_dent(0, 0, -1), peendem::invalid_argument);
}

TEST_CASE("random dents, large and small, on and over the edges: the cells whose centres they hold") {
  // 120 x 90 cells of 10 um; centres up to 0.3 mm beyond the area, radii from a tenth of a cell
  // to 40 cells. Cells whose centre is within 1e-9 of a dent's rim (either answer is right
  // after rounding) are left out of the comparison.
  const double u_min = -0.6e-3, v_min = 0.2e-3, cell = 1e-5;
  CoverageMap<double> map(u_min, u_min + 1.2e-3, v_min, v_min + 0.9e-3, cell);
  REQUIRE(map.cells_u() == 120);
  REQUIRE(map.cells_v() == 90);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> along(u_min - 0.3e-3, u_min + 1.5e-3),
      across(v_min - 0.3e-3, v_min + 1.2e-3), size(-1.0, std::log10(40.0));
  std::vector<std::uint32_t> expected(map.counts().size(), 0);
  std::vector<unsigned char> rim(map.counts().size(), 0);
  for (int k = 0; k < 300; ++k) {
    const double u = along(rng), v = across(rng), radius = cell * std::pow(10.0, size(rng));
    map.add_dent(u, v, radius);
    for (std::size_t j = 0; j < 90; ++j)
      for (std::size_t i = 0; i < 120; ++i) {
        const double d = std::hypot(u_min + (double(i) + 0.5) * cell - u,
                                    v_min + (double(j) + 0.5) * cell - v);
        expected[j * 120 + i] += d <= radius;
        if (std::abs(d - radius) <= 1e-9 * radius) rim[j * 120 + i] = 1;
      }
  }
  std::size_t compared = 0, differ = 0, dented = 0;
  for (std::size_t c = 0; c < expected.size(); ++c) {
    if (rim[c]) continue;
    ++compared;
    differ += map.counts()[c] != expected[c];
    dented += expected[c] > 0;
  }
  CHECK(compared > 10000);
  CHECK(dented > 1000);  // the dents do reach the area
  CHECK(differ == 0);
  CHECK(map.dents() == 300);
}

TEST_CASE("coverage of a uniform random stream follows Avrami's law") {
  // Target plane z = 30 mm; peened area 10 x 10 mm centred at (0, 0); dents of a = 0.1 mm from
  // the Hertz radius of the shot-target pair; impacts uniform on the area widened by a, so
  // every cell sees the same dent density lambda = N / A_wide (no edge effect):
  // E[C] = 1 - exp(-pi a^2 lambda).
  const PairProperties<double> pair{1.1e11, 4e10, 0.58e-3, 6e-6};
  const double a = 1e-4, side = 10e-3;
  const double force = 4.0 * pair.effective_youngs_modulus * a * a * a / (3.0 * pair.effective_radius);
  CoverageHistory<double> history(CoverageMap<double>(-side / 2, side / 2, -side / 2, side / 2, 1e-5),
                                  pair, Eigen::Vector3d(0, 0, 30e-3));
  const double wide = side + 2 * a, area = wide * wide;
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(-wide / 2, wide / 2);
  const std::size_t n = std::size_t(3.0 * area / (std::numbers::pi * a * a));  // C -> 0.95
  for (std::size_t k = 0; k < n; ++k) {
    TargetImpact<double> impact;
    impact.time = 1e-6 * double(k);
    impact.point = {u(rng), u(rng), 30e-3};
    impact.peak_normal_force = force;
    history.on_target_impact(impact);
  }
  REQUIRE(history.rows().size() == n);
  // Variance of the covered fraction of area S for a Boolean model of discs (two points r
  // apart are both uncovered with probability exp(-lambda (2 pi a^2 - lens(r)))):
  // Var C = (1 - C)^2 / S * int_0^2a 2 pi r (exp(lambda lens(r)) - 1) dr,
  // lens(r) = 2 a^2 acos(r / 2a) - r/2 sqrt(4 a^2 - r^2) (midpoint rule). Allow 4 sd.
  const auto standard_deviation = [&](double lambda, double coverage) {
    double integral = 0;
    const int steps = 2000;
    const double dr = 2 * a / steps;
    for (int s = 0; s < steps; ++s) {
      const double r = (s + 0.5) * dr;
      const double lens = 2 * a * a * std::acos(r / (2 * a)) - r / 2 * std::sqrt(4 * a * a - r * r);
      integral += 2 * std::numbers::pi * r * (std::exp(lambda * lens) - 1) * dr;
    }
    return std::sqrt((1 - coverage) * (1 - coverage) * integral / (side * side));
  };
  for (const double fraction : {0.1, 0.25, 0.5, 0.75, 1.0}) {
    const std::size_t k = std::size_t(fraction * double(n)) - 1;
    const double lambda = double(k + 1) / area;
    const double expected = 1 - std::exp(-std::numbers::pi * a * a * lambda);
    const double tolerance = 4 * standard_deviation(lambda, expected);
    INFO("impacts " << k + 1 << ": coverage " << history.rows()[k].coverage << ", Avrami "
                    << expected << " +- " << tolerance);
    CHECK(std::abs(history.rows()[k].coverage - expected) < tolerance);
    CHECK(history.rows()[k].impacts == k + 1);
  }
  for (std::size_t k = 1; k < n; ++k) CHECK(history.rows()[k].coverage >= history.rows()[k - 1].coverage);

  std::ostringstream csv;
  history.write_csv(csv);
  std::istringstream lines(csv.str());
  std::string line;
  std::getline(lines, line);
  CHECK(line == "time_s,impacts,coverage");
  std::size_t rows = 0;
  while (std::getline(lines, line)) ++rows;
  CHECK(rows == n);
}
