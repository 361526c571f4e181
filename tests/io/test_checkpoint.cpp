// Checkpoint and resume (io/checkpoint.hpp): a scene stopped halfway, written, read into a
// freshly built scene and run on gives byte for byte the impact log, the counters and the
// spot counts of the uninterrupted run, with fixed and with multi-rate stepping (also where a
// collision of two free shots lies many macro steps ahead); files of another composition or
// truncated files are rejected by name.
#include <doctest/doctest.h>

#include <filesystem>
#include <sstream>
#include <string>

#include "peendem/emit/circular_nozzle.hpp"
#include "peendem/emit/shot_list.hpp"
#include "peendem/io/checkpoint.hpp"
#include "peendem/io/coverage.hpp"
#include "peendem/observe/impact_log.hpp"
#include "peendem/observe/speed_windows.hpp"
#include "peendem/observe/statistics.hpp"
#include "peendem/restitution/fixed.hpp"
#include "peendem/restitution/impact_count_table.hpp"
#include "peendem/scene/paper_scene.hpp"
#include "peendem/scene/simulation.hpp"
#include "peendem/spatial/cell_list.hpp"
#include "peendem/spatial/no_pairs.hpp"
#include "support/invalid_argument.hpp"
#include "support/scene_shots.hpp"

using namespace peendem;

namespace {

#ifdef PEENDEM_SANITIZE
constexpr std::size_t shots = 40;
#else
constexpr std::size_t shots = 400;
#endif

auto make_scene(int substeps) {
  PaperScene<double> scene = paper_scene<double>(100.0, 75.0, shots);
  scene.nozzle.seed = 21;
  scene.nozzle.inner_diameter = 3e-3;  // a narrow jet: shot-shot contacts, repeated spots
  scene.settings.multi_rate.substeps = substeps;
  const double r = scene.nozzle.shot_radius;
  return Simulation(scene.settings, HertzMindlinExact{}, ImpactCountTable<double>{},
                    HashedCellList<double>(0.25 * r), CircularNozzle<double>(scene.nozzle),
                    ImpactLog<double>{}, CollisionCounter{}, EnergyDissipation<double>{},
                    ImpactSpeedStatistics<double>(100.0), ImpactSpeedWindows<double>(100.0, 50),
                    CoverageHistory<double>(CoverageMap<double>(-5e-3, 5e-3, -5e-3, 5e-3, 50e-6),
                                            sphere_wall(Material<double>::steel(), r,
                                                        sphere_mass(r, 7800.0),
                                                        Material<double>::steel())));
}

template <class Sim>
std::string fingerprint(const Sim& sim) {
  std::ostringstream out;
  sim.template observer<ImpactLog<double>>().write_csv(out);
  sim.template observer<CoverageHistory<double>>().write_csv(out);
  const auto& c = sim.template observer<CollisionCounter>();
  out << c.shot_target << ' ' << c.shot_shot << ' ' << sim.shots_emitted() << ' '
      << sim.steps() << ' ' << sim.particle_steps() << ' ' << sim.time() << ' '
      << sim.template observer<ImpactSpeedWindows<double>>().windows().size() << '\n';
  return out.str();
}

}  // namespace

TEST_CASE("a resumed scene continues exactly as the uninterrupted one") {
  for (int substeps : {0, 32}) {
    CAPTURE(substeps);
    auto whole = make_scene(substeps);
    whole.run({});
    const std::string expected = fingerprint(whole);
    REQUIRE(whole.observer<CollisionCounter>().shot_shot > 0);

    auto first = make_scene(substeps);
    first.run({.shots_emitted = shots / 2});
    REQUIRE(first.shots_in_flight() > 0);  // stopped mid-flight, contacts open
    std::stringstream file;
    save_checkpoint(first, file);

    auto resumed = make_scene(substeps);
    load_checkpoint(resumed, file);
    CHECK(resumed.time() == first.time());
    CHECK(resumed.shots_in_flight() == first.shots_in_flight());
    resumed.run({});
    CHECK(fingerprint(resumed) == expected);
    // Open contacts are restored in their order (core/detail/flat_map.hpp), so even the sums
    // over them, the energy ledger's, are the uninterrupted run's to the last bit.
    CHECK(resumed.observer<EnergyDissipation<double>>().shot_target ==
          whole.observer<EnergyDissipation<double>>().shot_target);
    const auto& a = resumed.energy();
    const auto& b = whole.energy();
    CHECK(a.shot_target_work == b.shot_target_work);
    CHECK(a.shot_shot_work == b.shot_shot_work);
    CHECK(a.gravity_work == b.gravity_work);
    CHECK(a.emitted == b.emitted);
    CHECK(a.removed == b.removed);
  }
}

TEST_CASE("a resumed multi-rate scene finds a collision of two free shots many steps ahead") {
  // A shot at 100 m/s runs into a resting one 3 mm away, far above the target. One macro step
  // (64 fine steps) is 0.4 mm of its flight: after two both fly free, and their collision
  // ahead is known only to certificates the checkpoint does not hold (scene/simulation.hpp,
  // activate_close_pairs); the resumed scene must find it again.
  using V3 = Eigen::Vector3d;
  const auto make = [] {
    SceneSettings<double> s;
    s.time_step = 0.2 * rayleigh_time_step(peendem_test::shot_radius, Material<double>::steel());
    s.target = Rectangle<double>(V3::Zero(), V3::UnitZ(), V3::UnitX(), 15e-3, 15e-3);
    s.domain_lower = V3(-30e-3, -30e-3, -1e-3);
    s.domain_upper = V3(30e-3, 30e-3, 21e-3);
    s.shot_limit = 2;
    s.multi_rate.substeps = 64;
    ShotList<double> list({peendem_test::shot_at(V3(0, 0, 5e-3), V3(100, 0, 0)),
                           peendem_test::shot_at(V3(3e-3, 1e-4, 5e-3), V3::Zero())});
    return Simulation(s, HertzMindlinExact{}, FixedRestitution<double>(0.4),
                      peendem_test::AllPairs{}, std::move(list), CollisionCounter{});
  };
  auto first = make();
  first.run({.steps = 2});
  REQUIRE(first.ballistic_particles().size() == 2);
  std::stringstream file;
  save_checkpoint(first, file);
  auto resumed = make();
  load_checkpoint(resumed, file);
  resumed.run({.simulated_time = 60e-6});
  CHECK(resumed.observer<CollisionCounter>().shot_shot == 1);
  auto whole = make();
  whole.run({.simulated_time = 60e-6});
  CHECK(whole.observer<CollisionCounter>().shot_shot == 1);
}

TEST_CASE("checkpoint files go through a temporary and are read back from disk") {
  const auto dir = std::filesystem::temp_directory_path() / "peendem_test_checkpoint";
  std::filesystem::create_directories(dir);
  const auto path = dir / "scene.ckpt";
  auto a = make_scene(16);
  a.run({.shots_emitted = 20});
  save_checkpoint(a, path);
  CHECK(std::filesystem::exists(path));
  CHECK(!std::filesystem::exists(dir / "scene.ckpt.tmp"));
  auto b = make_scene(16);
  load_checkpoint(b, path);
  CHECK(b.shots_emitted() == a.shots_emitted());
  CHECK(b.time() == a.time());
  // A missing file and a directory: the path and the reason.
  auto c = make_scene(16);
  using peendem_test::parameter_and_message_of;
  CHECK(parameter_and_message_of([&] { load_checkpoint(c, dir / "none.ckpt"); }) ==
        "checkpoint|checkpoint: " + (dir / "none.ckpt").string() +
            ": cannot open the file for reading");
  CHECK(parameter_and_message_of([&] { load_checkpoint(c, dir); }) ==
        "checkpoint|checkpoint: " + dir.string() + ": is a directory, not a file");
  std::filesystem::remove_all(dir);
}

TEST_CASE("a checkpoint of another composition, truncated or foreign, is rejected by name") {
  auto sim = make_scene(0);
  sim.run({.shots_emitted = 30});
  std::stringstream file;
  save_checkpoint(sim, file);
  const std::string bytes = file.str();

  using peendem_test::parameter_of;
  {  // another composition: no shot-shot contacts, fixed CoR
    PaperScene<double> scene = paper_scene<double>(100.0, 75.0, shots);
    Simulation other(scene.settings, HertzMindlinExact{}, FixedRestitution<double>(0.4),
                     NoPairs{}, CircularNozzle<double>(scene.nozzle), ImpactLog<double>{});
    std::stringstream in(bytes);
    CHECK(parameter_of([&] { load_checkpoint(other, in); }) == "checkpoint");
  }
  {  // truncated
    auto fresh = make_scene(0);
    std::stringstream in(bytes.substr(0, bytes.size() / 2));
    CHECK(parameter_of([&] { load_checkpoint(fresh, in); }) == "checkpoint");
  }
  {  // not a checkpoint
    auto fresh = make_scene(0);
    std::stringstream in(std::string("velocity = 100\n") + std::string(200, 'x'));
    CHECK(parameter_of([&] { load_checkpoint(fresh, in); }) == "checkpoint");
  }
}
