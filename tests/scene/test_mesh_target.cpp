// A triangle mesh as the scene's target (TargetGeometry's MeshTarget): a cube given as 12
// triangles takes the same impacts as the analytic Box (both sampled by dt), with fixed and
// multi-rate stepping, and a flat square as 2 triangles those of the Rectangle; a shot thrown
// into a concave corner touches both faces at once and leaves with both velocity components
// reversed.
#include <doctest/doctest.h>

#include <array>
#include <map>
#include <vector>

#include "peendem/emit/circular_nozzle.hpp"
#include "peendem/emit/shot_list.hpp"
#include "peendem/geometry/mesh.hpp"
#include "peendem/observe/impact_log.hpp"
#include "peendem/observe/statistics.hpp"
#include "peendem/restitution/fixed.hpp"
#include "peendem/scene/simulation.hpp"
#include "peendem/spatial/no_pairs.hpp"
#include "support/box_mesh.hpp"
#include "support/scene_shots.hpp"

using namespace peendem;
using peendem_test::box_mesh;
using peendem_test::shot_at;
using peendem_test::shot_radius;
using V3 = Eigen::Vector3d;
using Tri = std::array<std::uint32_t, 3>;

namespace {

#ifdef PEENDEM_SANITIZE
constexpr std::size_t shots = 10;
#else
constexpr std::size_t shots = 120;
#endif

std::map<std::uint64_t, TargetImpact<double>> stream(TargetGeometry<double> target, int substeps) {
  auto p = paper_nozzle_parameters<double>(100.0, 60.0);
  p.seed = 9;
  SceneSettings<double> s;
  s.time_step = 0.2 * rayleigh_time_step(shot_radius, Material<double>::steel());
  s.target = std::move(target);
  s.resolved_steps_per_contact = 0;  // a mesh's contacts are sampled by dt: compare like with like
  s.multi_rate.substeps = substeps;
  s.domain_lower = V3(-30e-3, -30e-3, -1e-3);
  s.domain_upper = V3(30e-3, 30e-3, 21e-3);
  s.shot_limit = shots;
  s.shot_target_friction = 0.3;
  Simulation sim(s, HertzMindlinExact{}, FixedRestitution<double>(0.4), NoPairs{},
                 CircularNozzle<double>(p), ImpactLog<double>{});
  sim.run({});
  std::map<std::uint64_t, TargetImpact<double>> by_id;
  for (const auto& r : sim.observer<ImpactLog<double>>().records()) by_id[r.shot_id] = r;
  return by_id;
}

/// Every shot's impact on the mesh is the one it made on the analytic wall: the same step,
/// point and rebound, to rounding.
void check_same_impacts(const std::map<std::uint64_t, TargetImpact<double>>& wall,
                        const std::map<std::uint64_t, TargetImpact<double>>& mesh) {
  REQUIRE(wall.size() == shots);
  REQUIRE(mesh.size() == wall.size());
  for (const auto& [id, b] : wall) {
    const auto& m = mesh.at(id);
    CHECK(m.time == b.time);
    CHECK((m.point - b.point).norm() <= 1e-12);
    CHECK((m.rebound_velocity - b.rebound_velocity).norm() <= 1e-9 * b.impact_speed);
    CHECK(m.peak_normal_force == doctest::Approx(b.peak_normal_force).epsilon(1e-9).scale(0));
  }
}

}  // namespace

TEST_CASE("a cube as 12 triangles takes the same impacts as the analytic Box") {
  const V3 lo(-15e-3, -15e-3, -30e-3), hi(15e-3, 15e-3, 0);
  for (int substeps : {0, 16}) {
    CAPTURE(substeps);
    const auto box = stream(Box<double>(lo, hi), substeps);
    const auto mesh = stream(MeshTarget<double>(box_mesh(lo, hi)), substeps);
    check_same_impacts(box, mesh);
  }
}

TEST_CASE("a flat square as 2 triangles takes the same impacts as the analytic Rectangle") {
  // A part without thickness: its bounding box is flat, and the scene's test of which shots
  // are near it (the Box that holds the mesh, Simulation::enclosing_box) must still hold it.
  const double l = 15e-3;
  const std::vector<V3> v = {V3(-l, -l, 0), V3(l, -l, 0), V3(l, l, 0), V3(-l, l, 0)};
  const std::vector<Tri> t = {{0, 1, 2}, {0, 2, 3}};  // normal +z
  for (int substeps : {0, 16}) {
    CAPTURE(substeps);
    const auto face =
        stream(Rectangle<double>(V3::Zero(), V3::UnitZ(), V3::UnitX(), l, l), substeps);
    const auto mesh = stream(MeshTarget<double>(TriangleMesh<double>(v, t)), substeps);
    check_same_impacts(face, mesh);
  }
}

TEST_CASE("a shot into a concave corner of a mesh touches both faces") {
  // An L-shaped part: the floor z = 0 (x > 0) and a wall x = 0 (z > 0), facing the corner.
  const double l = 5e-3;
  std::vector<V3> v = {V3(0, -l, 0), V3(l, -l, 0), V3(l, l, 0), V3(0, l, 0),
                       V3(0, -l, l), V3(0, l, l)};
  std::vector<Tri> t = {{0, 1, 2}, {0, 2, 3},   // floor, normal +z
                        {0, 3, 5}, {0, 5, 4}};  // wall, normal +x
  SceneSettings<double> s;
  s.time_step = 0.2 * rayleigh_time_step(shot_radius, Material<double>::steel());
  s.target = MeshTarget<double>(TriangleMesh<double>(v, t));
  s.domain_lower = V3(-1e-3, -l, -1e-3);
  s.domain_upper = V3(l, l, l);
  s.shot_limit = 1;
  // Aimed at the corner line at 45 degrees: it touches floor and wall at the same time.
  const double d = shot_radius + 0.5e-3;
  Simulation sim(s, HertzExact{}, FixedRestitution<double>(0.5), NoPairs{},
                 ShotList<double>({shot_at(V3(d, 0, d), V3(-10, 0, -10))}), ImpactLog<double>{});
  V3 last_velocity = V3::Zero();
  sim.run({.simulated_time = 2e-4}, [&](const auto& sim) {
    if (!sim.particles().empty()) last_velocity = sim.particles().velocity[0];
  });
  const auto& log = sim.observer<ImpactLog<double>>().records();
  REQUIRE(log.size() == 2);  // one episode per face
  CHECK(std::abs(log[0].time - log[1].time) <= s.time_step);
  CHECK(last_velocity.x() == doctest::Approx(5).epsilon(0.02).scale(0));  // e = 0.5 on each face
  CHECK(last_velocity.z() == doctest::Approx(5).epsilon(0.02).scale(0));
}
