// Every public constructor and factory that takes physical input, fed bad values: each must
// throw peendem::invalid_argument naming the parameter (issue: reliability). One row a case.
#include <doctest/doctest.h>

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "peendem/peendem.hpp"

using namespace peendem;
using V3 = Eigen::Vector3d;

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();
constexpr double inf = std::numeric_limits<double>::infinity();

struct Row {
  const char* what;
  const char* parameter;  ///< must appear in the exception's parameter() and message
  std::function<void()> make;
};

CircularNozzleParameters<double> nozzle() { return paper_nozzle_parameters<double>(100.0, 90.0); }

template <class F>
std::function<void()> nozzle_with(F&& change) {
  return [change] {
    auto p = nozzle();
    change(p);
    CircularNozzle<double> n(p);
  };
}

const Material<double> steel = Material<double>::steel();

std::vector<Row> rows() {
  return {
      // core
      {"negative Young's modulus", "youngs_modulus", [] { Material<double>(-1, 0.3, 7800); }},
      {"NaN Young's modulus", "youngs_modulus", [] { Material<double>(nan, 0.3, 7800); }},
      {"Poisson 0.5", "poisson_ratio", [] { Material<double>(200e9, 0.5, 7800); }},
      {"Poisson -1", "poisson_ratio", [] { Material<double>(200e9, -1.0, 7800); }},
      {"Poisson NaN", "poisson_ratio", [] { Material<double>(200e9, nan, 7800); }},
      {"zero density", "density", [] { Material<double>(200e9, 0.3, 0); }},
      {"infinite density", "density", [] { Material<double>(200e9, 0.3, inf); }},
      {"negative radius", "radius", [] { sphere_mass(-1e-3, 7800.0); }},
      {"zero mass pair", "mass", [] { sphere_wall(steel, 1e-3, 0.0, steel); }},
      {"two rigid bodies", "youngs_modulus",
       [] {
         const Material<double> rigid(inf, 0.3, 7800);
         sphere_sphere(rigid, 1e-3, 1e-6, rigid, 1e-3, 1e-6);
       }},
      {"Rayleigh step of a NaN radius", "radius", [] { rayleigh_time_step(nan, steel); }},
      {"Hertz impact at zero speed", "normal_speed",
       [] { hertz_impact(sphere_wall(steel, 1e-3, 1e-6, steel), 0.0); }},
      {"steps per contact, negative step", "dt", [] { steps_per_contact(1e-6, -1e-9); }},
      {"particle with infinite position", "position",
       [] {
         ParticleStore<double> s;
         ParticleInit<double> p;
         p.radius = 1e-3, p.mass = 1e-6, p.position.x() = inf;
         s.add(p);
       }},
      // contact
      {"CoR 0", "restitution", [] { ExactRestitution{}.alpha<HertzNormal>(0.0); }},
      {"CoR 1.5", "restitution", [] { TsujiDamping{}.alpha<HertzNormal>(1.5); }},
      {"CoR NaN", "restitution", [] { ExactRestitution{}.alpha<HertzNormal>(nan); }},
      {"tangential CoR 0", "tangential_restitution",
       [] { HertzMindlinExact{}.coefficients(sphere_wall(steel, 1e-3, 1e-6, steel), 0.4, 0.0, 0.3); }},
      {"negative friction", "friction",
       [] { HertzMindlinExact{}.coefficients(sphere_wall(steel, 1e-3, 1e-6, steel), 0.4, 0.4, -0.1); }},
      {"negative linear stiffness", "stiffness_N_per_m", [] { LinearNormal(-5.0); }},
      // integrate: a step above the stable limit, too few resolved steps
      {"fixed step above the stable limit", "dt",
       [] {
         const auto shot = Body<double>::solid_sphere(0.29e-3, 7800.0);
         const auto pair = sphere_wall(steel, shot.radius, shot.mass, steel);
         simulate_impact(HertzTsuji{}, impact_at_touch(shot, std::optional<Body<double>>{}, pair, 100.0, 90, 0.4, 0.4, 0),
                         FixedStep{1e-6});
       }},
      {"resolved contact with 2 steps", "steps_per_contact",
       [] {
         const auto shot = Body<double>::solid_sphere(0.29e-3, 7800.0);
         const auto pair = sphere_wall(steel, shot.radius, shot.mass, steel);
         simulate_impact(HertzExact{}, impact_at_touch(shot, std::optional<Body<double>>{}, pair, 100.0, 90, 0.4, 0.4, 0),
                         ResolvedContact{2});
       }},
      {"impact angle 0", "angle",
       [] {
         const auto shot = Body<double>::solid_sphere(0.29e-3, 7800.0);
         impact_at_touch(shot, std::optional<Body<double>>{}, sphere_wall(steel, shot.radius, shot.mass, steel),
                         100.0, 0.0, 0.4, 0.4, 0);
       }},
      // emit
      {"nozzle diameter 0", "inner_diameter", nozzle_with([](auto& p) { p.inner_diameter = 0; })},
      {"nozzle narrower than a shot", "inner_diameter", nozzle_with([](auto& p) { p.inner_diameter = 0.5e-3; })},
      {"negative mass flow", "mass_flow_rate", nozzle_with([](auto& p) { p.mass_flow_rate = -1; })},
      {"NaN speed", "speed", nozzle_with([](auto& p) { p.speed = nan; })},
      {"angle of attack 0", "angle_of_attack", nozzle_with([](auto& p) { p.angle_of_attack = 0; })},
      {"angle of attack 120", "angle_of_attack", nozzle_with([](auto& p) { p.angle_of_attack = 120; })},
      {"negative distance", "distance", nozzle_with([](auto& p) { p.distance = -0.02; })},
      {"divergence 90", "divergence_half_angle", nozzle_with([](auto& p) { p.divergence_half_angle = 90; })},
      {"speed spread 1", "speed_spread", nozzle_with([](auto& p) { p.speed_spread = 1; })},
      {"nozzle facing away from the target", "axis",
       nozzle_with([](auto& p) {
         p.distance = CircularNozzleParameters<double>::unset;
         p.angle_of_attack = CircularNozzleParameters<double>::unset;
         p.exit_point = V3(0, 0, 0.02);
         p.axis = V3(0, 0, 1);
       })},
      // restitution
      {"fixed CoR 0", "normal", [] { FixedRestitution<double>(0.0, 0.4); }},
      {"fixed tangential CoR 2", "tangential", [] { FixedRestitution<double>(0.4, 2.0); }},
      {"empty CoR table", "normal_table", [] { ImpactCountTable<double>(std::vector<double>{}); }},
      {"CoR table entry above 1", "normal_table", [] { ImpactCountTable<double>({0.4, 1.2}); }},
      {"non-monotone speed axis", "impact_speeds",
       [] { ImpactConditionTable<double>({100, 50}, {45, 90}, {0.4, 0.4, 0.4, 0.4}); }},
      {"table size mismatch", "normal_values",
       [] { ImpactConditionTable<double>({50, 100}, {45, 90}, {0.4, 0.4, 0.4}); }},
      {"zero influence radius", "influence_radius", [] { SpotCounter<double>(0.0); }},
      // geometry
      {"plane with zero normal", "normal", [] { Plane<double>(V3::Zero(), V3::Zero()); }},
      {"plane with NaN point", "point", [] { Plane<double>(V3(nan, 0, 0), V3::UnitZ()); }},
      {"box with inverted corners", "max_corner", [] { Box<double>(V3(1, 1, 1), V3(0, 0, 0)); }},
      {"rectangle of negative width", "half_width_u",
       [] { Rectangle<double>(V3::Zero(), V3::UnitZ(), V3::UnitX(), -1.0, 1.0); }},
      // spatial
      {"negative skin", "skin", [] { HashedCellList<double>{-1e-3}; }},
      {"NaN skin", "skin", [] { HashedCellList<double>{nan}; }},
      {"zero cell size", "cell_size", [] { HashedCellList<double>(1e-3, 0.0); }},
  };
}

}  // namespace

TEST_CASE("bad input: every row throws peendem::invalid_argument naming its parameter") {
  for (const auto& row : rows()) {
    CAPTURE(row.what);
    CAPTURE(row.parameter);
    bool threw = false;
    try {
      row.make();
    } catch (const peendem::invalid_argument& e) {
      threw = true;
      CHECK(e.parameter().find(row.parameter) != std::string::npos);
      CHECK(std::string(e.what()).find(row.parameter) != std::string::npos);
    } catch (const std::exception& e) {
      FAIL_CHECK("threw another exception: " << e.what());
      threw = true;
    }
    CHECK_MESSAGE(threw, "no exception for: " << row.what);
  }
}
