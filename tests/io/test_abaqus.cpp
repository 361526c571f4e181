// io/abaqus*.hpp: Hertz contact radius, impact grouping invariants (brute force), the block
// mesh, the deck round trip through parse_abaqus_input, a user's static file, and reading
// CalculiX stress output.
#include <doctest/doctest.h>

#include "support/invalid_argument.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <numeric>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "peendem/io/abaqus.hpp"
#include "peendem/io/abaqus_mesh.hpp"
#include "peendem/io/abaqus_parse.hpp"
#include "peendem/io/calculix.hpp"

using namespace peendem;

namespace {

using peendem_test::message_of;

/// Uniform random impacts on [0, side]^2 at z = 0, times 0, 1, 2, ... in shuffled order.
template <class T>
std::vector<FemImpact<T>> random_impacts(std::size_t n, T side, T radius, T force,
                                         std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, double(side));
  std::vector<std::size_t> times(n);
  std::iota(times.begin(), times.end(), std::size_t(0));
  std::shuffle(times.begin(), times.end(), rng);
  std::vector<FemImpact<T>> impacts;
  for (std::size_t i = 0; i < n; ++i) {
    FemImpact<T> m;
    m.time = T(times[i]);
    m.point = {T(u(rng)), T(u(rng)), T(0)};
    m.force = {T(0.1) * force, T(-0.2) * force, -force};
    m.contact_radius = radius;
    impacts.push_back(m);
  }
  return impacts;
}

/// The same arithmetic as the grouping (squared in-plane distance in T), so borderline pairs
/// compare alike.
template <class T>
bool closer_than(const FemImpact<T>& a, const FemImpact<T>& b, T separation) {
  const T dx = a.point.x() - b.point.x(), dy = a.point.y() - b.point.y();
  return dx * dx + dy * dy < separation * separation;
}

AbaqusDeck parse_text(const std::string& text) {
  std::istringstream in(text);
  return parse_abaqus_input(in);
}

}  // namespace

TEST_CASE_TEMPLATE("hertz_contact_radius is sqrt(R* delta) at F = 4/3 E* sqrt(R*) delta^1.5", T,
                   double, float) {
  const T e_star = T(200e9 / (2 * (1 - 0.09))), r_star = T(0.58e-3);
  for (const T delta : {T(1e-7), T(5e-6), T(3e-5)}) {
    const T force = T(4) / T(3) * e_star * std::sqrt(r_star) * std::pow(delta, T(1.5));
    CHECK(hertz_contact_radius(force, r_star, e_star) ==
          doctest::Approx(std::sqrt(r_star * delta)).epsilon(1e-5).scale(0));
  }
  CHECK(hertz_contact_radius(T(0), r_star, e_star) == T(0));
  CHECK(message_of([&] { (void)hertz_contact_radius(T(-1), r_star, e_star); })
            .find("normal_force = -1") != std::string::npos);
  CHECK(message_of([&] { (void)hertz_contact_radius(T(1), T(0), e_star); })
            .find("effective_radius") != std::string::npos);
}

TEST_CASE("fem_impact_from_record: force into the target along -normal, Hertz radius") {
  struct Record {
    double time;
    Eigen::Vector3d point;
    double peak_normal_force;
  } record{1.5e-3, {1e-4, -2e-4, 0.0}, 300.0};
  const PairProperties<double> pair{1.1e11, 4e10, 0.58e-3, 6e-6};
  const FemImpact<double> up = fem_impact_from_record(record, pair);
  CHECK(up.time == 1.5e-3);
  CHECK(up.point == record.point);
  CHECK(up.force.x() == 0.0);
  CHECK(up.force.z() == -300.0);
  CHECK(up.contact_radius == doctest::Approx(std::cbrt(3 * 300.0 * 0.58e-3 / (4 * 1.1e11))));
  const FemImpact<double> tilted =
      fem_impact_from_record(record, pair, Eigen::Vector3d(0.0, 3.0, 4.0));
  CHECK(tilted.force.y() == doctest::Approx(-300.0 * 0.6));
  CHECK(tilted.force.z() == doctest::Approx(-300.0 * 0.8));
}

TEST_CASE_TEMPLATE("group_impacts: invariants against brute force", T, double, float) {
  // Dilute: 1500 spots of radius 0.1 mm on 20 x 20 mm, separation 4 a = 0.4 mm.
  const std::size_t n = 1500;
  const T radius = T(1e-4);
  FemImpact<T> largest;
  largest.contact_radius = radius;
  const T separation = default_separation(std::vector<FemImpact<T>>{largest});
  CHECK(separation == doctest::Approx(4e-4));
  const auto impacts = random_impacts<T>(n, T(20e-3), radius, T(300), 7);
  const auto groups = group_impacts(impacts, separation);

  std::vector<std::size_t> group_of(n, groups.size()), seen(n, 0);
  for (std::size_t g = 0; g < groups.size(); ++g) {
    CHECK_FALSE(groups[g].empty());
    for (std::size_t k = 0; k < groups[g].size(); ++k) {
      const std::size_t i = groups[g][k];
      ++seen[i], group_of[i] = g;
      if (k > 0) CHECK(impacts[groups[g][k - 1]].time < impacts[i].time);  // time order
    }
  }
  CHECK(std::all_of(seen.begin(), seen.end(), [](std::size_t s) { return s == 1; }));
  std::size_t violations = 0, order_breaks = 0, not_earliest = 0, interacting = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t needed = 0;  // 1 + highest group of an earlier interacting impact
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i || !closer_than(impacts[i], impacts[j], separation)) continue;
      if (group_of[i] == group_of[j]) ++violations;
      if (impacts[j].time < impacts[i].time) {
        ++interacting;
        if (group_of[j] >= group_of[i]) ++order_breaks;
        needed = std::max(needed, group_of[j] + 1);
      }
    }
    if (needed != group_of[i]) ++not_earliest;
  }
  CHECK(violations == 0);
  CHECK(order_breaks == 0);
  CHECK(not_earliest == 0);
  CHECK(interacting > 0);  // the case does exercise conflicts
  MESSAGE(n << " impacts in " << groups.size() << " steps (" << interacting
            << " interacting time-ordered pairs)");
  CHECK(groups.size() * 50 < n);

  // Deterministic, and independent of the input order (same impacts, permuted).
  CHECK(group_impacts(impacts, separation) == groups);
  std::vector<std::size_t> perm(n);
  std::iota(perm.begin(), perm.end(), std::size_t(0));
  std::reverse(perm.begin(), perm.end());
  std::vector<FemImpact<T>> permuted;
  for (std::size_t p : perm) permuted.push_back(impacts[p]);
  const auto regrouped = group_impacts(permuted, separation);
  REQUIRE(regrouped.size() == groups.size());
  for (std::size_t g = 0; g < groups.size(); ++g) {
    std::vector<std::size_t> back;
    for (std::size_t k : regrouped[g]) back.push_back(perm[k]);
    CHECK(back == groups[g]);
  }
}

TEST_CASE("group_impacts: edge cases") {
  const std::vector<FemImpact<double>> none;
  CHECK(group_impacts(none, 1e-3).empty());
  // Three impacts at one spot: one per step, in time order (times 2, 0, 1).
  std::vector<FemImpact<double>> same(3, FemImpact<double>{0.0, {1e-3, 1e-3, 0}, {0, 0, -1}, 1e-4});
  same[0].time = 2, same[1].time = 0, same[2].time = 1;
  CHECK(group_impacts(same, 1e-4) == std::vector<std::vector<std::size_t>>{{1}, {2}, {0}});
  CHECK(group_impacts(same, 0.0) == std::vector<std::vector<std::size_t>>{{1, 2, 0}});
  // Exactly the separation apart: allowed in one step.
  std::vector<FemImpact<double>> pair{{0.0, {0, 0, 0}, {0, 0, -1}, 1e-4},
                                      {1.0, {3e-4, 4e-4, 0}, {0, 0, -1}, 1e-4}};
  CHECK(group_impacts(pair, 5e-4).size() == 1);
  CHECK(group_impacts(pair, 5.0001e-4).size() == 2);
  CHECK(message_of([&] { (void)group_impacts(pair, -1.0); }).find("separation_m = -1") !=
        std::string::npos);
  pair[1].contact_radius = 0;
  CHECK(message_of([&] { (void)group_impacts(pair, 1e-3); }).find("impact.contact_radius") !=
        std::string::npos);
}

TEST_CASE("block mesh: counts, grading, orientation, node sets") {
  BlockTarget<double> block;
  block.length_x = 3e-3, block.length_y = 2e-3, block.depth = 1.5e-3;
  block.elements_x = 6, block.elements_y = 4, block.elements_z = 5, block.grading_ratio = 1.5;
  block.center_x = 1e-3;
  const auto t = block.layer_thicknesses();
  REQUIRE(t.size() == 5);
  CHECK(std::accumulate(t.begin(), t.end(), 0.0) == doctest::Approx(1.5e-3).epsilon(1e-12).scale(0));
  for (std::size_t k = 1; k < t.size(); ++k) CHECK(t[k] / t[k - 1] == doctest::Approx(1.5));
  // Closed form of the first layer: depth (r - 1) / (r^n - 1).
  CHECK(t[0] == doctest::Approx(1.5e-3 * 0.5 / (std::pow(1.5, 5) - 1)));

  const StaticModel<double> model = block_static_model(block);
  CHECK(model.mesh.nodes.size() == 7 * 5 * 6);
  CHECK(model.mesh.elements.size() == 6 * 4 * 5);
  CHECK(model.mesh.surface_nodes.size() == 7 * 5);

  const AbaqusDeck deck = parse_text(model.text);
  REQUIRE(deck.nodes.size() == 7 * 5 * 6);
  REQUIRE(deck.elements.size() == 6 * 4 * 5);
  const auto& top = deck.node_sets.at("PEENDEM_TOP");
  const auto& base = deck.node_sets.at("PEENDEM_BASE");
  CHECK(top.size() == 35);
  CHECK(base.size() == 35);
  for (long id : top) CHECK(deck.nodes.at(id).z() == 0.0);
  for (long id : base) CHECK(deck.nodes.at(id).z() == -1.5e-3);
  double x_lo = 1, x_hi = -1;
  for (const auto& [id, x] : deck.nodes) x_lo = std::min(x_lo, x.x()), x_hi = std::max(x_hi, x.x());
  CHECK(x_lo == doctest::Approx(-0.5e-3));
  CHECK(x_hi == doctest::Approx(2.5e-3));
  // Every element: nodes 1-2-4 span the lower face, 5 sits above 1: positive volume, and its
  // height equals its layer's thickness.
  std::set<long> used;
  for (const AbaqusElement& e : deck.elements) {
    REQUIRE(e.type == "C3D8");
    REQUIRE(e.nodes.size() == 8);
    const Eigen::Vector3d p1 = deck.nodes.at(e.nodes[0]), p2 = deck.nodes.at(e.nodes[1]),
                          p4 = deck.nodes.at(e.nodes[3]), p5 = deck.nodes.at(e.nodes[4]);
    CHECK((p2 - p1).cross(p4 - p1).dot(p5 - p1) > 0);
    const double height = p5.z() - p1.z();
    CHECK(std::any_of(t.begin(), t.end(),
                      [&](double tk) { return std::abs(tk - height) < 1e-12; }));
    used.insert(e.nodes.begin(), e.nodes.end());
  }
  CHECK(used.size() == deck.nodes.size());
  for (const char* k : {"MATERIAL", "ELASTIC", "PLASTIC", "SOLID SECTION", "BOUNDARY"})
    CHECK(std::count(deck.model_keywords.begin(), deck.model_keywords.end(), k) == 1);
  CHECK(model.text.find("2.000000000000e+11, 3.000000000000e-01") != std::string::npos);
  CHECK(model.text.find("5.000000000000e+08, 0.000000000000e+00\n8.000000000000e+08, "
                        "1.000000000000e-01") != std::string::npos);
  CHECK(model.text.find("PEENDEM_BASE, 3, 3") != std::string::npos);  // roller base
  block.base_support = BaseSupport::clamped;
  CHECK(block_static_model(block).text.find("PEENDEM_BASE, 1, 3") != std::string::npos);

  block.grading_ratio = 0.5;
  CHECK(message_of([&] { (void)block_static_model(block); }).find("grading_ratio = 0.5") !=
        std::string::npos);
  CHECK(message_of([&] {
          (void)ElasticPlasticMaterial<double>(200e9, 0.3, {{500e6, 0.0}, {400e6, 0.1}});
        }).find("hardening.yield_stress") != std::string::npos);
  CHECK(message_of([&] {
          (void)ElasticPlasticMaterial<double>(200e9, 0.3, {{500e6, 0.01}});
        }).find("hardening[0].plastic_strain") != std::string::npos);
}

namespace {

struct RoundTrip {
  std::vector<FemImpact<double>> impacts;
  StaticModel<double> model;
  AbaqusExport<double> exported;
  std::string text;
  AbaqusDeck deck;
};

RoundTrip round_trip(const AbaqusExportOptions<double>& options, std::size_t n = 120) {
  BlockTarget<double> block;
  block.length_x = block.length_y = 6e-3, block.depth = 2e-3;
  block.elements_x = block.elements_y = 40, block.elements_z = 4;
  block.center_x = block.center_y = 3e-3;
  RoundTrip r;
  r.model = block_static_model(block);
  // Spots 0.5 to 5.5 mm; 300 N with a 0.11 mm Hertz radius (the load radius is larger).
  r.impacts = random_impacts<double>(n, 5e-3, 1.1e-4, 300.0, 11);
  for (auto& m : r.impacts) m.point += Eigen::Vector3d(0.5e-3, 0.5e-3, 0.0);
  std::ostringstream out;
  r.exported = write_abaqus_input(out, r.model, r.impacts, options);
  r.text = out.str();
  r.deck = parse_text(r.text);
  return r;
}

}  // namespace

TEST_CASE("deck round trip: node sets, one load step per group, totals preserved") {
  const RoundTrip r = round_trip({});
  const auto& impacts = r.impacts;
  const auto& deck = r.deck;
  const double cap = AbaqusExportOptions<double>{}.max_mean_pressure_pa;
  const double load_radius_expected = std::sqrt(300.0 / (std::numbers::pi * cap));
  REQUIRE(load_radius_expected > 1.1e-4);
  CHECK(r.exported.separation_m == doctest::Approx(4 * load_radius_expected));
  MESSAGE(impacts.size() << " impacts in " << r.exported.groups.size() << " load steps");
  CHECK(r.exported.groups.size() < impacts.size() / 4);

  // Node sets: exactly the top nodes within the load radius (brute force), nearest first.
  const auto& top = deck.node_sets.at("PEENDEM_TOP");
  for (std::size_t i = 0; i < impacts.size(); ++i) {
    const auto& set = deck.node_sets.at(impact_node_set(i));
    std::vector<long> expected;
    for (long id : top) {
      const Eigen::Vector3d& x = deck.nodes.at(id);
      if (std::hypot(x.x() - impacts[i].point.x(), x.y() - impacts[i].point.y()) <=
          load_radius_expected)
        expected.push_back(id);
    }
    std::vector<long> sorted = set;
    std::sort(sorted.begin(), sorted.end());
    CHECK(sorted == expected);
    CHECK(set.size() >= 2);
  }

  // Steps: load (NLGEOM, STATIC, loads) then unload (OP=NEW, no loads), per group.
  REQUIRE(deck.steps.size() == 2 * r.exported.groups.size());
  for (std::size_t s = 0; s < deck.steps.size(); ++s) {
    const AbaqusStep& step = deck.steps[s];
    CHECK(step.nlgeom);
    CHECK(step.procedures == std::vector<std::string>{"STATIC"});
    const bool last = s + 1 == deck.steps.size();
    CHECK((std::count(step.keywords.begin(), step.keywords.end(), "EL PRINT") == 1) == last);
    if (s % 2 == 1) {
      CHECK(step.cload_op_new);
      CHECK(step.cloads.empty());
      continue;
    }
    CHECK_FALSE(step.cload_op_new);
    // Which impacts the step loads: those whose node sets carry its loads.
    std::map<long, double> load;  // node -> z force
    for (const AbaqusCload& c : step.cloads) {
      REQUIRE(c.node_set.empty());
      CHECK(c.dof == 3);  // normal only by default
      load[c.node] += c.value;
    }
    const auto& group = r.exported.groups[s / 2];
    std::set<long> group_nodes;
    double step_total = 0;
    for (std::size_t i : group) {
      const auto& set = deck.node_sets.at(impact_node_set(i));
      double total = 0;
      for (long id : set) {
        CHECK(group_nodes.insert(id).second);  // disjoint within the step
        total += load[id];
      }
      CHECK(total == doctest::Approx(impacts[i].force.z()).epsilon(1e-11).scale(0));
      step_total += impacts[i].force.z();
    }
    CHECK(group_nodes.size() == load.size());  // nothing loaded outside the group's sets
    double written = 0;
    for (const auto& [id, f] : load) written += f;
    CHECK(written == doctest::Approx(step_total).epsilon(1e-11).scale(0));
  }

  // Hertz weights: the nearest node carries the most.
  for (std::size_t i = 0; i < impacts.size(); ++i) {
    const auto& w = r.exported.impact_weights[i];
    CHECK(std::accumulate(w.begin(), w.end(), 0.0) == doctest::Approx(1.0));
    CHECK(*std::max_element(w.begin(), w.end()) == w.front());
  }
  // Output element set: centroids inside the impacts' bounding rectangle.
  const auto& out = deck.element_sets.at("PEENDEM_PEENED");
  CHECK(out == r.exported.output_elements);
  CHECK(out.size() > 0);
  CHECK(out.size() < r.model.mesh.elements.size());

  // Deterministic text.
  CHECK(round_trip({}).text == r.text);
}

TEST_CASE("deck round trip: full force vector, equal shares, no pressure cap") {
  AbaqusExportOptions<double> options;
  options.direction = LoadDirection::full_vector;
  options.spread = LoadSpread::equal;
  options.max_mean_pressure_pa = 0;  // load on the Hertz circle (0.11 mm; node spacing 0.15)
  options.separation_m = 0.5e-3;
  const RoundTrip r = round_trip(options, 60);
  CHECK(r.exported.separation_m == 0.5e-3);
  for (std::size_t s = 0; s < r.deck.steps.size(); s += 2) {
    std::map<std::pair<long, int>, double> load;
    for (const AbaqusCload& c : r.deck.steps[s].cloads) load[{c.node, c.dof}] += c.value;
    for (std::size_t i : r.exported.groups[s / 2]) {
      const auto& set = r.deck.node_sets.at(impact_node_set(i));
      CHECK_FALSE(set.empty());
      for (int dof = 1; dof <= 3; ++dof) {
        double total = 0;
        for (long id : set) {
          total += load[{id, dof}];
          CHECK(load[{id, dof}] ==
                doctest::Approx(r.impacts[i].force[dof - 1] / double(set.size())).epsilon(1e-11).scale(0));
        }
        CHECK(total == doctest::Approx(r.impacts[i].force[dof - 1]).epsilon(1e-11).scale(0));
      }
    }
  }
  // A contact radius below the node spacing still loads a node: the nearest (brute force).
  for (std::size_t i = 0; i < r.impacts.size(); ++i) {
    const auto& set = r.deck.node_sets.at(impact_node_set(i));
    if (set.size() != 1) continue;
    double best = 1;
    long best_id = 0;
    for (long id : r.deck.node_sets.at("PEENDEM_TOP")) {
      const Eigen::Vector3d& x = r.deck.nodes.at(id);
      const double d = std::hypot(x.x() - r.impacts[i].point.x(), x.y() - r.impacts[i].point.y());
      if (d < best) best = d, best_id = id;
    }
    CHECK(set.front() == best_id);
  }
}

TEST_CASE("user static file: surface nodes found, deck merged after its model data") {
  std::ifstream file(PEENDEM_TEST_DATA_DIR "/io/two_element_block.inp");
  REQUIRE(file);
  const StaticModel<double> model = user_static_model(file, 1e-9);
  CHECK(model.mesh.nodes.size() == 12);
  CHECK(model.mesh.elements.size() == 2);
  CHECK(model.mesh.elements[0].nodes.size() == 8);  // the continued record
  CHECK(model.mesh.surface_z == doctest::Approx(0.2e-3));
  std::set<long> surface;
  for (std::size_t n : model.mesh.surface_nodes) surface.insert(model.mesh.nodes[n].id);
  CHECK(surface == std::set<long>{107, 108, 109, 110, 111, 112});

  const std::vector<FemImpact<double>> impacts{
      {0.0, {0.26e-3, 0.1e-3, 0.2e-3}, {0, 0, -100}, 1e-5},
      {1.0, {0.9e-3, 0.45e-3, 0.2e-3}, {0, 0, -50}, 1e-5}};
  AbaqusExportOptions<double> options;
  options.max_mean_pressure_pa = 0;
  std::ostringstream out;
  const auto exported = write_abaqus_input(out, model, impacts, options);
  const std::string text = out.str();
  CHECK(text.rfind(model.text, 0) == 0);  // the user's text first, verbatim
  const AbaqusDeck deck = parse_text(text);
  CHECK(deck.node_sets.at("IMPACT_0") == std::vector<long>{108});  // nearest node
  CHECK(deck.node_sets.at("IMPACT_1") == std::vector<long>{112});
  CHECK(exported.groups.size() == 1);  // 0.7 mm apart > 4 x 0.01 mm
  REQUIRE(deck.steps.size() == 2);
  REQUIRE(deck.steps[0].cloads.size() == 2);
  CHECK(deck.steps[0].cloads[0].value == -100.0);
  // Output: element 2's centroid (0.75, 0.25) mm lies in the impacts' rectangle
  // [0.26, 0.9] x [0.1, 0.45] mm, element 1's (0.25, 0.25) does not.
  CHECK(exported.output_elements == std::vector<long>{2});
  // One impact: an empty rectangle holds no centroid, so the nearest column (element 1).
  std::ostringstream single;
  CHECK(write_abaqus_input(single, model,
                           std::vector<FemImpact<double>>{{0.0, {0.3e-3, 0.2e-3, 0.2e-3},
                                                           {0, 0, -10}, 1e-5}})
            .output_elements == std::vector<long>{1});

  std::istringstream with_step(model.text + "*STEP\n*STATIC\n*END STEP\n");
  CHECK(message_of([&] { (void)user_static_model(with_step, 1e-9); }).find("static_input") !=
        std::string::npos);
}

TEST_CASE("parser: GENERATE, set references, errors name the line") {
  const AbaqusDeck deck = parse_text(
      "*NODE\n1,0,0,0\n2,1,0,0\n*NSET,NSET=a,GENERATE\n1,9,4\n*nset,nset=B\na, 20\n"
      "*STEP\n*STATIC\n0.1,1.\n*CLOAD\nb, 2, -1.5D+01\n7, 3, +2.5e1\n*END STEP\n");
  CHECK(deck.node_sets.at("A") == std::vector<long>{1, 5, 9});
  CHECK(deck.node_sets.at("B") == std::vector<long>{1, 5, 9, 20});
  REQUIRE(deck.steps.size() == 1);
  CHECK(deck.steps[0].static_data == std::vector<double>{0.1, 1.0});
  REQUIRE(deck.steps[0].cloads.size() == 2);
  CHECK(deck.steps[0].cloads[0].node_set == "B");
  CHECK(deck.steps[0].cloads[0].value == -15.0);
  CHECK(deck.steps[0].cloads[1].node == 7);
  CHECK(deck.steps[0].cloads[1].value == 25.0);
  try {
    (void)parse_text("*NODE\n1, 0, 0, 0\nx, 1, 2, 3\n");
    FAIL("no error");
  } catch (const abaqus_parse_error& e) {
    CHECK(std::string(e.what()).find("line 3") != std::string::npos);
  }
  CHECK_THROWS_AS((void)parse_text("*STEP\n*STATIC\n"), abaqus_parse_error);
}

TEST_CASE("export options are validated") {
  const StaticModel<double> model = block_static_model(BlockTarget<double>{});
  const std::vector<FemImpact<double>> impacts{{0.0, {0, 0, 0}, {0, 0, -1}, 1e-4}};
  std::ostringstream out;
  AbaqusExportOptions<double> options;
  options.initial_increment = 0;
  CHECK(message_of([&] { (void)write_abaqus_input(out, model, impacts, options); })
            .find("initial_increment = 0") != std::string::npos);
  options = {};
  options.max_mean_pressure_pa = -1;
  CHECK(message_of([&] { (void)write_abaqus_input(out, model, impacts, options); })
            .find("max_mean_pressure_pa") != std::string::npos);
  CHECK(message_of([&] {
          (void)write_abaqus_input(out, model, std::vector<FemImpact<double>>{});
        }).find("impacts") != std::string::npos);
  // The default block spans [-1, 1] mm: a spot at x = 5 mm is off the face.
  const std::vector<FemImpact<double>> off{{0.0, {5e-3, 0, 0}, {0, 0, -1}, 1e-4}};
  CHECK(message_of([&] { (void)write_abaqus_input(out, model, off); })
            .find("impact.point of impact 0 = (0.005, 0)") != std::string::npos);
}

TEST_CASE("CalculiX .dat: last stress block, element means, profile by depth, CSV") {
  // A generated block of 2 x 1 x 2 elements in uniform layers.
  BlockTarget<double> block;
  block.length_x = 2e-3, block.length_y = 1e-3, block.depth = 2e-3;
  block.elements_x = 2, block.elements_y = 1, block.elements_z = 2, block.grading_ratio = 1;
  const StaticModel<double> model = block_static_model(block);
  // Elements 1, 2 in the top layer (centroid depth 0.5 mm), 3, 4 below (1.5 mm). Fortran
  // E14.7 fields touch when negative; an earlier block (time 1) must be ignored.
  const std::string dat =
      "\n stresses (elem, integ.pnt.,sxx,syy,szz,sxy,sxz,syz) for set X and time  0.1E+01\n\n"
      "         1   1  9.000000E+09  9.000000E+09  0.0E+00  0.0E+00  0.0E+00  0.0E+00\n"
      "\n stresses (elem, integ.pnt.,sxx,syy,szz,sxy,sxz,syz) for set X and time  0.2E+01\n\n"
      "         1   1 -1.000000E+08-3.000000E+08  1.0E+00  2.0E+00  3.0E+00  4.0E+00\n"
      "         1   2 -3.000000E+08-5.000000E+08  1.0E+00  2.0E+00  3.0E+00  4.0E+00\n"
      "         2   1 -6.000000E+08 -4.000000E+08 1.0E+00 2.0E+00 3.0E+00 4.0E+00\n"
      "         3   1  2.000000E+08  1.000000E+08 1.0E+00 2.0E+00 3.0E+00 4.0E+00\n"
      "         4   1  4.000000E+08  3.000000E+08 1.0E+00 2.0E+00 3.0E+00 4.0E+00\n"
      "\n displacements (vx,vy,vz) for set Y and time 0.2E+01\n"
      "         1  1.0E+00 2.0E+00 3.0E+00\n";
  std::istringstream in(dat);
  const auto stress = read_calculix_element_stress(in);
  REQUIRE(stress.size() == 4);
  CHECK(stress.at(1)[0] == doctest::Approx(-2e8));
  CHECK(stress.at(1)[1] == doctest::Approx(-4e8));
  CHECK(stress.at(1)[5] == doctest::Approx(4.0));
  const auto profile = residual_stress_profile(model.mesh, {1, 2, 3, 4}, stress);
  REQUIRE(profile.size() == 2);
  CHECK(profile[0].depth_m == doctest::Approx(0.5e-3));
  CHECK(profile[0].s11_pa == doctest::Approx(-4e8));  // (-2e8 - 6e8) / 2
  CHECK(profile[0].s22_pa == doctest::Approx(-4e8));  // (-4e8 - 4e8) / 2
  CHECK(profile[1].depth_m == doctest::Approx(1.5e-3));
  CHECK(profile[1].s11_pa == doctest::Approx(3e8));
  CHECK(profile[1].s22_pa == doctest::Approx(2e8));
  std::ostringstream csv;
  write_residual_stress_csv(csv, profile);
  std::istringstream lines(csv.str());
  std::string header, first;
  std::getline(lines, header), std::getline(lines, first);
  CHECK(header == "depth_m,s11_Pa,s22_Pa");
  // Shortest round-trip numbers (std::to_chars): read back exactly.
  std::istringstream fields(first);
  std::vector<double> values;
  for (std::string f; std::getline(fields, f, ',');) values.push_back(std::stod(f));
  REQUIRE(values.size() == 3);
  CHECK(values[0] == profile[0].depth_m);
  CHECK(values[1] == profile[0].s11_pa);
  CHECK(values[2] == profile[0].s22_pa);
}
