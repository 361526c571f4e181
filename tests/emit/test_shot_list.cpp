// ShotList: time order, the emit_until contract and the ballistic advance (closed form).
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <limits>
#include <vector>

#include "peendem/emit/shot_list.hpp"

using peendem::ScheduledShot;
using peendem::ShotList;

namespace {
template <class T>
ScheduledShot<T> shot(T time, T x, T vz) {
  ScheduledShot<T> s;
  s.emission_time = time;
  s.particle.position = Eigen::Matrix<T, 3, 1>(x, 0, 1);
  s.particle.velocity = Eigen::Matrix<T, 3, 1>(0, 0, vz);
  s.particle.radius = T(0.29e-3);
  s.particle.mass = T(8e-7);
  return s;
}
}  // namespace

static_assert(peendem::Emitter<ShotList<double>>);
static_assert(!peendem::Emitter<std::vector<double>>);  // no scalar_type, no emit_until

TEST_CASE_TEMPLATE("shot list emits in time order, each once, advanced ballistically", T, double,
                   float) {
  using V = Eigen::Matrix<T, 3, 1>;
  const V gravity(0, 0, T(-9.81));
  ShotList<T> list({shot<T>(T(3e-3), T(3), T(-10)), shot<T>(T(1e-3), T(1), T(-10)),
                    shot<T>(T(2e-3), T(2), T(-20)), shot<T>(T(2e-3), T(4), T(-30))},
                   gravity);
  struct Got {
    T x, z, vz, time;
  };
  std::vector<Got> got;
  auto sink = [&](const peendem::ParticleInit<T>& p, T time) {
    got.push_back({p.position[0], p.position[2], p.velocity[2], time});
  };
  list.emit_until(T(0.5e-3), sink);
  CHECK(got.empty());
  list.emit_until(T(2e-3), sink);
  REQUIRE(got.size() == 3);
  CHECK(list.shots_emitted() == 3);
  // Order by time; equal times keep the given order (x = 2 before x = 4).
  CHECK(got[0].x == T(1));
  CHECK(got[1].x == T(2));
  CHECK(got[2].x == T(4));
  // z(t) = z0 + vz dt - g dt^2 / 2, vz(t) = vz0 - g dt for the first shot, dt = 1e-3.
  const double dt = 1e-3;
  CHECK(double(got[0].z) == doctest::Approx(1 - 10 * dt - 0.5 * 9.81 * dt * dt).epsilon(1e-6).scale(0));
  CHECK(double(got[0].vz) == doctest::Approx(-10 - 9.81 * dt).epsilon(1e-6).scale(0));
  CHECK(double(got[1].z) == doctest::Approx(1.0).epsilon(1e-7).scale(0));  // emitted exactly at 2e-3
  CHECK(got[0].time == T(1e-3));
  list.emit_until(T(1), sink);
  REQUIRE(got.size() == 4);
  CHECK(got[3].x == T(3));
  list.emit_until(T(2), sink);
  CHECK(got.size() == 4);
  CHECK(list.shots_emitted() == list.size());
}

TEST_CASE("shot list validation names the parameter") {
  auto bad_radius = shot<double>(0, 0, 0);
  bad_radius.particle.radius = 0;
  CHECK_THROWS_WITH_AS(ShotList<double>({bad_radius}), doctest::Contains("radius"),
                       peendem::invalid_argument);
  auto bad_time = shot<double>(std::numeric_limits<double>::quiet_NaN(), 0, 0);
  CHECK_THROWS_WITH_AS(ShotList<double>({bad_time}), doctest::Contains("emission_time"),
                       peendem::invalid_argument);
  auto bad_velocity = shot<double>(0, 0, std::numeric_limits<double>::infinity());
  CHECK_THROWS_WITH_AS(ShotList<double>({bad_velocity}), doctest::Contains("velocity"),
                       peendem::invalid_argument);
}
