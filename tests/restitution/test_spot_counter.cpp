// SpotCounter against a brute-force count; TargetPlaneCoordinates against the closed form.
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <cstddef>
#include <random>
#include <vector>

#include "peendem/restitution/spot_counter.hpp"

using peendem::SpotCounter;

TEST_CASE_TEMPLATE("spot counter matches a brute-force count", T, double, float) {
  using V2 = Eigen::Matrix<T, 2, 1>;
  std::mt19937_64 engine(2024);
  const auto uniform = [&](double lo, double hi) {
    return lo + (hi - lo) * double(engine() >> 11) * 0x1.0p-53;
  };
  // Radii from a tenth of a shot diameter to a few; impacts over a 10 mm square around a
  // point off the origin (negative cell indices included), and a dense 1 mm cluster.
  for (double radius : {0.058e-3, 0.29e-3, 0.58e-3, 1.5e-3}) {
    CAPTURE(radius);
    SpotCounter<T> counter{T(radius)};
    std::vector<V2> earlier;
    std::size_t total_neighbours = 0;
    for (int i = 0; i < 3000; ++i) {
      const bool clustered = i % 3 == 0;
      const V2 p = clustered ? V2(T(uniform(-0.5e-3, 0.5e-3)), T(uniform(-0.5e-3, 0.5e-3)))
                             : V2(T(uniform(-6e-3, 4e-3)), T(uniform(-3e-3, 7e-3)));
      std::size_t brute = 0;
      for (const V2& q : earlier) brute += (q - p).squaredNorm() <= T(radius) * T(radius);
      REQUIRE(counter.count(p) == brute);
      REQUIRE(counter.count_and_record(p) == brute);
      earlier.push_back(p);
      total_neighbours += brute;
    }
    CHECK(counter.size() == 3000);
    CHECK(total_neighbours > 0);
  }
}

TEST_CASE("spot counter: first hit is 0, repeats count, boundary and clear") {
  SpotCounter<double> counter;  // r = 0.58e-3
  CHECK(counter.influence_radius() == 0.58e-3);
  using V2 = Eigen::Vector2d;
  CHECK(counter.count_and_record(V2(0, 0)) == 0);
  CHECK(counter.count_and_record(V2(0, 0)) == 1);
  CHECK(counter.count_and_record(V2(0.5e-3, 0)) == 2);
  CHECK(counter.count(V2(1.0e-3, 0)) == 1);  // only the one at 0.5 mm is within 0.58 mm
  CHECK(counter.count(V2(-0.4e-3, -0.4e-3)) == 2);
  CHECK(counter.count(V2(0.25e-3, 0.3e-3)) == 3);  // 0.39 mm from all three
  CHECK(counter.count(V2(0, 0.57e-3)) == 2);       // 0.76 mm from the one at 0.5 mm
  counter.clear();
  CHECK(counter.size() == 0);
  CHECK(counter.count(V2(0, 0)) == 0);
  CHECK_THROWS_AS(SpotCounter<double>(0.0), peendem::invalid_argument);
  CHECK_THROWS_AS(counter.record(V2(std::nan(""), 0)), peendem::simulation_error);
  // Far-away points (cell indices beyond 32 bits) are still counted correctly.
  counter.record(V2(1e7, -1e7));
  CHECK(counter.count(V2(1e7 + 1e-4, -1e7)) == 1);
  CHECK(counter.count(V2(0, 0)) == 0);
}

TEST_CASE("target plane coordinates") {
  using V3 = Eigen::Vector3d;
  const peendem::TargetPlaneCoordinates<double> flat;
  CHECK((flat(V3(1, 2, 3)) - Eigen::Vector2d(1, 2)).norm() == 0.0);
  // Plane y = 1 with normal +y: x-axis +x, y-axis = n x x = -z.
  const peendem::TargetPlaneCoordinates<double> side(V3(0, 1, 0), V3(0, 3, 0), V3(1, 1, 0));
  CHECK((side(V3(2, 5, 4)) - Eigen::Vector2d(2, -4)).norm() < 1e-15);
  CHECK_THROWS_AS(peendem::TargetPlaneCoordinates<double>(V3::Zero(), V3::Zero()),
                  peendem::invalid_argument);
  CHECK_THROWS_AS(peendem::TargetPlaneCoordinates<double>(V3::Zero(), V3::UnitX(), V3::UnitX()),
                  peendem::invalid_argument);
}
