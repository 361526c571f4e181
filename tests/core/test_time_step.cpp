// Rayleigh step and Hertz closed forms (validation.md, scene.md, Chung & Ooi 2011).
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

#include "peendem/core/time_step.hpp"

using peendem::Material;

TEST_CASE_TEMPLATE("Rayleigh step of the paper's shot is 3.1346e-7 s", T, double, float) {
  const auto steel = Material<T>::steel();
  const T tr = peendem::rayleigh_time_step(T(0.29e-3), steel);
  CHECK(double(tr) == doctest::Approx(3.1346e-7).epsilon(1e-4).scale(0));
  CHECK_THROWS_AS(peendem::rayleigh_time_step(T(-1), steel), peendem::invalid_argument);
}

TEST_CASE("Hertz impact of the paper's shot matches scene.md's table") {
  const auto steel = Material<double>::steel();
  const double r = 0.29e-3, m = peendem::sphere_mass(r, 7800.0);
  const auto p = peendem::sphere_wall(steel, r, m, steel);
  struct Row {
    double v, d_max, f_max, t_c;
  };
  const Row rows[] = {{50, 1.5836e-5, 157.24, 9.322e-7},
                      {75, 2.1904e-5, 255.79, 8.596e-7},
                      {100, 2.7573e-5, 361.25, 8.115e-7}};
  for (const auto& row : rows) {
    CAPTURE(row.v);
    const auto h = peendem::hertz_impact(p, row.v);
    CHECK(h.max_overlap == doctest::Approx(row.d_max).epsilon(2e-4).scale(0));
    CHECK(h.peak_force == doctest::Approx(row.f_max).epsilon(2e-4).scale(0));
    CHECK(h.contact_duration == doctest::Approx(row.t_c).epsilon(2e-4).scale(0));
    // energy identity 1/2 m* v^2 = 2/5 F_max d_max
    CHECK(0.5 * m * row.v * row.v == doctest::Approx(0.4 * h.peak_force * h.max_overlap));
  }
  const double tr = peendem::rayleigh_time_step(r, steel);
  CHECK(peendem::steps_per_contact(peendem::hertz_contact_duration(p, 100.0), 0.2 * tr) ==
        doctest::Approx(12.9).epsilon(5e-3).scale(0));
  CHECK_THROWS_AS(peendem::hertz_impact(p, 0.0), peendem::invalid_argument);
  CHECK_THROWS_AS(peendem::steps_per_contact(1e-6, -1.0), peendem::invalid_argument);
}

TEST_CASE("Hertz closed forms reproduce Chung & Ooi tests 1-3") {
  struct Row {
    const char* name;
    double radius, youngs, poisson, density, speed;
    bool pair;  // two identical spheres each at `speed` head-on, else sphere on a rigid plane
    double d_max, f_max, t_c;
  };
  const Row rows[] = {
      {"glass pair", 0.010, 48e9, 0.20, 2800, 10, true, 274.11e-6, 10.697e3, 40.339e-6},
      {"limestone pair", 0.010, 20e9, 0.25, 2500, 10, true, 368.30e-6, 7.108e3, 54.201e-6},
      {"Al alloy on plane", 0.1, 70e9, 0.30, 2699, 0.2, false, 49.717e-6, 11.370e3, 731.66e-6},
      {"Mg alloy on plane", 0.1, 40e9, 0.35, 1800, 0.2, false, 52.123e-6, 7.233e3, 767.07e-6},
      {"Al oxide on plane", 2.5e-3, 380e9, 0.23, 4000, 3.9, false, 8.089e-6, 615.35, 6.105e-6},
      {"cast iron on plane", 2.5e-3, 100e9, 0.25, 7000, 3.9, false, 17.189e-6, 506.76, 12.972e-6},
  };
  const Material<double> rigid(std::numeric_limits<double>::infinity(), 0.3, 1.0);
  for (const auto& row : rows) {
    CAPTURE(row.name);
    const Material<double> mat(row.youngs, row.poisson, row.density);
    const double m = peendem::sphere_mass(row.radius, row.density);
    const auto p = row.pair ? peendem::sphere_sphere(mat, row.radius, m, mat, row.radius, m)
                            : peendem::sphere_wall(mat, row.radius, m, rigid);
    const double v = row.pair ? 2 * row.speed : row.speed;
    const auto h = peendem::hertz_impact(p, v);
    CHECK(h.max_overlap == doctest::Approx(row.d_max).epsilon(5e-4).scale(0));
    CHECK(h.peak_force == doctest::Approx(row.f_max).epsilon(5e-4).scale(0));
    CHECK(h.contact_duration == doctest::Approx(row.t_c).epsilon(5e-4).scale(0));
  }
}
