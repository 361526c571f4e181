// Shot-target restitution policies: traits, table lookup and saturation, validation messages,
// bilinear interpolation against a bilinear function, and the hardening curve against an
// independent least-squares fit of the paper's Table 1.
#include <doctest/doctest.h>

#include "support/invalid_argument.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include "peendem/restitution/fixed.hpp"
#include "peendem/restitution/hardening_curve.hpp"
#include "peendem/restitution/impact_condition_table.hpp"
#include "peendem/restitution/impact_count_table.hpp"
#include "peendem/restitution/impact_info.hpp"

using peendem::ImpactInfo;

namespace {
using peendem_test::parameter_of;
template <class T>
ImpactInfo<T> hit(std::uint32_t spot_count, T speed = T(100), T angle = T(90)) {
  return {speed, angle, spot_count};
}
const double paper_table[] = {0.396, 0.540, 0.583, 0.763};
}  // namespace

// Every policy satisfies the concept and states what it reads.
static_assert(peendem::RestitutionModel<peendem::FixedRestitution<double>, double>);
static_assert(peendem::RestitutionModel<peendem::ImpactCountTable<float>, float>);
static_assert(peendem::RestitutionModel<peendem::HardeningCurve<double>, double>);
static_assert(peendem::RestitutionModel<peendem::ImpactConditionTable<double>, double>);
static_assert(peendem::RestitutionModel<peendem::ImpactConditionTableByCount<double>, double>);
static_assert(!peendem::FixedRestitution<double>::needs_spot_count &&
              !peendem::FixedRestitution<double>::needs_impact_conditions);
static_assert(peendem::ImpactCountTable<double>::needs_spot_count &&
              !peendem::ImpactCountTable<double>::needs_impact_conditions);
static_assert(peendem::HardeningCurve<double>::needs_spot_count);
static_assert(!peendem::ImpactConditionTable<double>::needs_spot_count &&
              peendem::ImpactConditionTable<double>::needs_impact_conditions);
static_assert(peendem::ImpactConditionTableByCount<double>::needs_spot_count &&
              peendem::ImpactConditionTableByCount<double>::needs_impact_conditions);
// A fixed CoR is two numbers, nothing more.
static_assert(sizeof(peendem::FixedRestitution<double>) == 2 * sizeof(double));

TEST_CASE_TEMPLATE("fixed restitution", T, double, float) {
  const peendem::FixedRestitution<T> paper(T(0.4));
  const peendem::FixedRestitution<T> split{T(0.4), T(0.7)};
  for (std::uint32_t n : {0u, 1u, 10u}) {
    CHECK(paper.normal(hit<T>(n)) == T(0.4));
    CHECK(paper.tangential(hit<T>(n, T(3), T(20))) == T(0.4));
    CHECK(split.tangential(hit<T>(n)) == T(0.7));
  }
  CHECK(parameter_of([] { peendem::FixedRestitution<T>(T(0), T(0.5)); }) == "normal");
  CHECK(parameter_of([] { peendem::FixedRestitution<T>(T(0.5), T(1.01)); }) == "tangential");
  // (void): without it clang reads the statement as a declaration of a variable quiet_NaN.
  CHECK(parameter_of([] {
          (void)peendem::FixedRestitution<T>(std::numeric_limits<T>::quiet_NaN());
        }) == "normal");
  CHECK_NOTHROW(peendem::FixedRestitution<T>(T(1)));
}

TEST_CASE_TEMPLATE("impact count table: the paper's values, saturating", T, double, float) {
  const peendem::ImpactCountTable<T> table;
  for (std::uint32_t k = 0; k < 4; ++k) {
    CHECK(table.normal(hit<T>(k)) == T(paper_table[k]));
    CHECK(table.tangential(hit<T>(k)) == T(paper_table[k]));
  }
  for (std::uint32_t k : {4u, 5u, 100u, 4000000000u}) CHECK(table.normal(hit<T>(k)) == T(0.763));
  CHECK(hit<T>(0).impact_number() == 1);

  const peendem::ImpactCountTable<T> user({T(0.5), T(0.6)}, {T(0.9)});
  CHECK(user.normal(hit<T>(0)) == T(0.5));
  CHECK(user.normal(hit<T>(7)) == T(0.6));
  CHECK(user.tangential(hit<T>(0)) == T(0.9));
  CHECK(user.tangential(hit<T>(3)) == T(0.9));

  CHECK(parameter_of([] { peendem::ImpactCountTable<T>(std::vector<T>{}); }) == "normal_table");
  CHECK(parameter_of([] { peendem::ImpactCountTable<T>({T(0.5), T(0), T(0.7)}); }) ==
        "normal_table[1]");
  CHECK(parameter_of([] { peendem::ImpactCountTable<T>({T(0.5)}, {T(0.5), T(1.5)}); }) ==
        "tangential_table[1]");
}

namespace {
// Least squares of e(n) = a - (a - b) exp(-(n - 1)/c) to the table, for fixed c: the model is
// linear in (a, b); the bound a <= 1 is enforced by refitting b with a = 1 when violated.
struct Fit {
  double rss, a, b;
};
Fit fit_for_decay(double c, bool bounded) {
  double s11 = 0, s12 = 0, s22 = 0, t1 = 0, t2 = 0;
  double x[4];
  for (int k = 0; k < 4; ++k) {
    x[k] = std::exp(-k / c);
    const double u = 1 - x[k], v = x[k], y = paper_table[k];
    s11 += u * u, s12 += u * v, s22 += v * v, t1 += u * y, t2 += v * y;
  }
  const double det = s11 * s22 - s12 * s12;
  double a = (t1 * s22 - t2 * s12) / det, b = (s11 * t2 - s12 * t1) / det;
  if (bounded && a > 1) {
    a = 1;
    double num = 0, den = 0;  // 1 - y = (1 - b) x
    for (int k = 0; k < 4; ++k) num += x[k] * (1 - paper_table[k]), den += x[k] * x[k];
    b = 1 - num / den;
  }
  double rss = 0;
  for (int k = 0; k < 4; ++k) rss += std::pow(a - (a - b) * x[k] - paper_table[k], 2);
  return {rss, a, b};
}
double best_decay(bool bounded, double lo, double hi) {
  // Coarse log scan, then golden-section refinement around the best node.
  double best = lo;
  for (double c = lo; c < hi; c *= 1.01)
    if (fit_for_decay(c, bounded).rss < fit_for_decay(best, bounded).rss) best = c;
  double a = best / 1.02, b = best * 1.02;
  const double g = (std::sqrt(5.0) - 1) / 2;
  for (int i = 0; i < 200; ++i) {
    const double m1 = b - g * (b - a), m2 = a + g * (b - a);
    if (fit_for_decay(m1, bounded).rss < fit_for_decay(m2, bounded).rss)
      b = m2;
    else
      a = m1;
  }
  return 0.5 * (a + b);
}
}  // namespace

TEST_CASE("hardening curve default: the bounded least-squares fit of the paper's table") {
  const double c = best_decay(true, 0.05, 1000.0);
  const Fit f = fit_for_decay(c, true);
  const auto shipped = peendem::SaturatingHardening<double>::paper_fit();
  CHECK(f.a == 1.0);  // the bound e_inf <= 1 is active, as the header says
  CHECK(shipped.saturated_restitution() == f.a);
  CHECK(shipped.first_impact_restitution() == doctest::Approx(f.b).epsilon(1e-6).scale(0));
  CHECK(shipped.decay_impacts() == doctest::Approx(c).epsilon(1e-5).scale(0));
  // Residual stated in the header: 4.912e-3.
  double rss = 0;
  const peendem::HardeningCurve<double> curve;
  for (std::uint32_t k = 0; k < 4; ++k) {
    const double e = curve.normal(hit<double>(k));
    CHECK(std::abs(e - paper_table[k]) < 0.06);
    CHECK(curve.tangential(hit<double>(k)) == e);
    rss += std::pow(e - paper_table[k], 2);
  }
  CHECK(rss == doctest::Approx(4.912e-3).epsilon(1e-3).scale(0));
  CHECK(rss <= f.rss * (1 + 1e-9));
  // Unbounded, a larger decay always fits better and e_inf leaves (0, 1]: why the bound.
  CHECK(fit_for_decay(1000.0, false).rss < fit_for_decay(c, false).rss);
  CHECK(fit_for_decay(1000.0, false).a > 1.0);
  // Monotone and saturating toward e_inf.
  for (std::uint32_t k = 1; k < 50; ++k)
    CHECK(curve.normal(hit<double>(k)) > curve.normal(hit<double>(k - 1)));
  CHECK(curve.normal(hit<double>(1000)) == doctest::Approx(1.0));
}

TEST_CASE("hardening curve with a user callable, checked when used") {
  peendem::HardeningCurve linear([](std::uint32_t n) { return 0.3 + 0.1 * n; });
  static_assert(std::is_same_v<decltype(linear.normal(hit<double>(0))), double>);
  CHECK(linear.normal(hit<double>(0)) == doctest::Approx(0.4));
  CHECK(linear.normal(hit<double>(6)) == doctest::Approx(1.0));
  CHECK_THROWS_AS((void)linear.normal(hit<double>(7)), peendem::simulation_error);  // e(8) = 1.1
  CHECK_THROWS_WITH((void)linear.tangential(hit<double>(7)), doctest::Contains("e(8)"));

  using Fn = std::function<float(std::uint32_t)>;
  const peendem::HardeningCurve<float, Fn> split(Fn([](std::uint32_t) { return 0.5f; }),
                                                 Fn([](std::uint32_t) { return -1.0f; }));
  CHECK(split.normal(hit<float>(3)) == 0.5f);
  CHECK_THROWS_AS((void)split.tangential(hit<float>(3)), peendem::simulation_error);
  peendem::HardeningCurve nan_curve(
      [](std::uint32_t) { return std::numeric_limits<double>::quiet_NaN(); });
  CHECK_THROWS_AS((void)nan_curve.normal(hit<double>(0)), peendem::simulation_error);

  CHECK(parameter_of([] { peendem::SaturatingHardening<double>(0, 0.8, 2); }) ==
        "first_impact_restitution");
  CHECK(parameter_of([] { peendem::SaturatingHardening<double>(0.4, 1.2, 2); }) ==
        "saturated_restitution");
  CHECK(parameter_of([] { peendem::SaturatingHardening<double>(0.4, 0.8, 0); }) ==
        "decay_impacts");
}

TEST_CASE_TEMPLATE("impact condition table reproduces a bilinear function exactly", T, double,
                   float) {
  // f(v, theta) = c0 + c1 v + c2 theta + c3 v theta on uneven axes; bilinear interpolation is
  // exact for it inside every cell, and clamping gives the edge value outside.
  const auto f = [](double v, double th) {
    return 0.2 + 2e-3 * v + 2e-3 * th + 1e-5 * v * th;
  };
  const std::vector<double> speeds{20, 50, 60, 100, 140}, angles{15, 30, 45, 75, 90};
  std::vector<T> sv(speeds.begin(), speeds.end()), av(angles.begin(), angles.end()), values,
      tangential;
  for (double v : speeds)
    for (double th : angles) {
      values.push_back(T(f(v, th) * 0.5));
      tangential.push_back(T(f(v, th) * 0.4));
    }
  const peendem::ImpactConditionTable<T> table(sv, av, values, tangential);
  const double tol = std::is_same_v<T, float> ? 2e-6 : 1e-13;
  for (double v = 0; v <= 160; v += 3.7)
    for (double th = 0; th <= 90; th += 2.3) {
      const double vc = std::clamp(v, 20.0, 140.0), tc = std::clamp(th, 15.0, 90.0);
      const ImpactInfo<T> impact{T(v), T(th), 0};
      REQUIRE(double(table.normal(impact)) == doctest::Approx(0.5 * f(vc, tc)).epsilon(tol).scale(0));
      REQUIRE(double(table.tangential(impact)) == doctest::Approx(0.4 * f(vc, tc)).epsilon(tol).scale(0));
    }
  // Nodes are reproduced, and one-node axes are constant along themselves.
  CHECK(table.normal({T(60), T(45), 0}) == values[2 * 5 + 2]);
  const peendem::ImpactConditionTable<T> by_angle({T(100)}, {T(0), T(90)}, {T(0.3), T(0.6)});
  CHECK(double(by_angle.normal({T(5), T(30), 0})) == doctest::Approx(0.4).epsilon(tol).scale(0));
  CHECK(double(by_angle.tangential({T(500), T(60), 0})) == doctest::Approx(0.5).epsilon(tol).scale(0));
  CHECK_THROWS_AS((void)table.normal({std::numeric_limits<T>::quiet_NaN(), T(45), 0}),
                  peendem::simulation_error);
}

TEST_CASE("impact condition tables by impact count saturate at the last table") {
  using Table = peendem::ImpactConditionTable<double>;
  const peendem::ImpactConditionTableByCount<double> tables(
      {Table({50, 100}, {90}, {0.3, 0.4}), Table({50, 100}, {90}, {0.5, 0.6})});
  CHECK(tables.normal({75, 90, 0}) == doctest::Approx(0.35));
  CHECK(tables.normal({75, 90, 1}) == doctest::Approx(0.55));
  CHECK(tables.tangential({100, 10, 9}) == doctest::Approx(0.6));
  CHECK(parameter_of([] { peendem::ImpactConditionTableByCount<double>({}); }) == "tables");
}

TEST_CASE("impact condition table validation names the parameter") {
  using Table = peendem::ImpactConditionTable<double>;
  using V = std::vector<double>;
  CHECK(parameter_of([] { Table(V{}, V{90}, V{}); }) == "impact_speeds");
  CHECK(parameter_of([] { Table(V{50, 50}, V{90}, V{0.4, 0.4}); }) == "impact_speeds");
  CHECK(parameter_of([] { Table(V{50, 100}, V{90, 45}, V{0.4, 0.4, 0.4, 0.4}); }) ==
        "impact_angles");
  CHECK(parameter_of([] { Table(V{50, 100}, V{std::nan("")}, V{0.4, 0.4}); }) ==
        "impact_angles[0]");
  CHECK(parameter_of([] { Table(V{50, 100}, V{90}, V{0.4}); }) == "normal_values");
  CHECK(parameter_of([] { Table(V{50, 100}, V{90}, V{0.4, 1.2}); }) == "normal_values[1]");
  CHECK(parameter_of([] { Table(V{50, 100}, V{90}, V{0.4, 0.5}, V{0.4}); }) ==
        "tangential_values");
  CHECK(parameter_of([] { Table(V{50, 100}, V{90}, V{0.4, 0.5}, V{0.0, 0.5}); }) ==
        "tangential_values[0]");
}
