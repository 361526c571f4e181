// Material validation and effective pair properties against the closed forms.
#include <doctest/doctest.h>

#include "support/invalid_argument.hpp"

#include <cmath>
#include <limits>
#include <string>

#include "peendem/core/effective.hpp"
#include "peendem/core/material.hpp"

using peendem::Material;

namespace {
using peendem_test::message_of;
}  // namespace

TEST_CASE_TEMPLATE("material stores and derives shear modulus", T, double, float) {
  const Material<T> m(T(200e9), T(0.3), T(7800));
  CHECK(m.youngs_modulus() == T(200e9));
  CHECK(m.shear_modulus() == doctest::Approx(200e9 / 2.6).epsilon(1e-6).scale(0));
  CHECK_FALSE(m.rigid());
}

TEST_CASE("material validation names the parameter, the value and the range") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Row {
    double e, nu, rho;
    const char* parameter;
  };
  const Row rows[] = {{-1.0, 0.3, 7800, "youngs_modulus"}, {0.0, 0.3, 7800, "youngs_modulus"},
                      {nan, 0.3, 7800, "youngs_modulus"},  {200e9, 0.5, 7800, "poisson_ratio"},
                      {200e9, 0.7, 7800, "poisson_ratio"}, {200e9, -1.0, 7800, "poisson_ratio"},
                      {200e9, nan, 7800, "poisson_ratio"}, {200e9, 0.3, 0.0, "density"},
                      {200e9, 0.3, -5.0, "density"},       {200e9, 0.3, nan, "density"}};
  for (const auto& row : rows) {
    CAPTURE(row.parameter);
    CHECK_THROWS_AS(Material<double>(row.e, row.nu, row.rho), peendem::invalid_argument);
    const std::string msg = message_of([&] { Material<double>(row.e, row.nu, row.rho); });
    CHECK(msg.find(row.parameter) != std::string::npos);
    CHECK(msg.find("allowed range") != std::string::npos);
  }
  CHECK(message_of([] { Material<double>(200e9, 0.5, 7800); }).find("(-1, 0.5)") !=
        std::string::npos);
  CHECK_NOTHROW(Material<double>(std::numeric_limits<double>::infinity(), 0.3, 7800));
}

TEST_CASE_TEMPLATE("effective properties: sphere-sphere and sphere-wall", T, double, float) {
  const Material<T> a(T(200e9), T(0.3), T(7800));
  const Material<T> b(T(70e9), T(0.25), T(2700));
  const T r1 = T(1e-3), r2 = T(3e-3), m1 = T(2e-5), m2 = T(5e-4);
  const auto p = peendem::sphere_sphere(a, r1, m1, b, r2, m2);
  const double e_expect = 1.0 / ((1 - 0.09) / 200e9 + (1 - 0.0625) / 70e9);
  const double g1 = 200e9 / 2.6, g2 = 70e9 / 2.5;
  const double g_expect = 1.0 / ((2 - 0.3) / g1 + (2 - 0.25) / g2);
  CHECK(double(p.effective_youngs_modulus) == doctest::Approx(e_expect).epsilon(1e-6).scale(0));
  CHECK(double(p.effective_shear_modulus) == doctest::Approx(g_expect).epsilon(1e-6).scale(0));
  CHECK(double(p.effective_radius) == doctest::Approx(0.75e-3).epsilon(1e-6).scale(0));
  CHECK(double(p.effective_mass) == doctest::Approx(2e-5 * 5e-4 / (5.2e-4)).epsilon(1e-6).scale(0));

  const auto w = peendem::sphere_wall(a, r1, m1, b);
  CHECK(double(w.effective_youngs_modulus) == doctest::Approx(e_expect).epsilon(1e-6).scale(0));
  CHECK(w.effective_radius == r1);
  CHECK(w.effective_mass == m1);
}

TEST_CASE("the paper's shot on the steel target: E* = 1.0989e11 Pa") {
  const auto steel = Material<double>::steel();
  const double r = 0.29e-3, m = peendem::sphere_mass(r, 7800.0);
  CHECK(m == doctest::Approx(7.9685e-7).epsilon(1e-4).scale(0));
  const auto w = peendem::sphere_wall(steel, r, m, steel);
  CHECK(w.effective_youngs_modulus == doctest::Approx(1.0989e11).epsilon(1e-4).scale(0));
  // A rigid wall keeps only the shot's compliance: E* = E/(1-nu^2).
  const Material<double> rigid(std::numeric_limits<double>::infinity(), 0.3, 7800);
  const auto wr = peendem::sphere_wall(steel, r, m, rigid);
  CHECK(wr.effective_youngs_modulus == doctest::Approx(200e9 / 0.91).epsilon(1e-12).scale(0));
  CHECK_THROWS_AS(peendem::sphere_wall(rigid, r, m, rigid), peendem::invalid_argument);
}

TEST_CASE("pair and sphere factories reject bad geometry") {
  const auto steel = Material<double>::steel();
  CHECK(message_of([&] { peendem::sphere_wall(steel, -1e-3, 1e-6, steel); }).find("radius") !=
        std::string::npos);
  CHECK(message_of([&] { peendem::sphere_wall(steel, 1e-3, 0.0, steel); }).find("mass") !=
        std::string::npos);
  CHECK(message_of([&] { peendem::sphere_sphere(steel, 1e-3, 1e-6, steel, 0.0, 1e-6); })
            .find("radius") != std::string::npos);
  CHECK(message_of([] { peendem::sphere_mass(0.0, 7800.0); }).find("radius") !=
        std::string::npos);
  CHECK(message_of([] { peendem::sphere_mass(1e-3, -1.0); }).find("density") !=
        std::string::npos);
}
