// io/calculix.hpp: a small peening case run in CalculiX (skipped without `ccx` on PATH and in
// sanitizer builds): 36 impacts of 300 N in 4 load steps on a 2.4 x 2.4 x 2 mm block must give
// compressive in-plane residual stress just below the peened face and tensile stress deeper
// (the sign pattern of a self-equilibrated peening profile, not a number).
#include <doctest/doctest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "peendem/io/calculix.hpp"

using namespace peendem;

TEST_CASE("CalculiX: peened block has compressive residual stress below the face") {
#ifdef PEENDEM_SANITIZE
  MESSAGE("skipped under PEENDEM_SANITIZE: the CalculiX run takes tens of seconds");
  return;
#else
  if (!calculix_available()) {
    MESSAGE("skipped: ccx is not on PATH (Debian package calculix-ccx)");
    return;
  }
  BlockTarget<double> block;
  block.length_x = block.length_y = 2.4e-3, block.depth = 2e-3;
  block.elements_x = block.elements_y = 12, block.elements_z = 8, block.grading_ratio = 1.4;
  const StaticModel<double> model = block_static_model(block);

  // Four sweeps of a 3 x 3 lattice of pitch 0.5 mm, shifted by half a pitch in x and/or y and
  // jittered by up to 20 um: with a separation of 0.45 mm each sweep is one step.
  const double pitch = 0.5e-3, force = 300.0;
  const double radius = hertz_contact_radius(force, 0.58e-3, 200e9 / (2 * (1 - 0.09)));
  const double shift[4][2] = {{0, 0}, {0.5, 0}, {0, 0.5}, {0.5, 0.5}};
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> jitter(-20e-6, 20e-6);
  std::vector<FemImpact<double>> impacts;
  for (const auto& s : shift)
    for (int i = -1; i <= 1; ++i)
      for (int j = -1; j <= 1; ++j) {
        FemImpact<double> m;
        m.time = double(impacts.size()) * 1e-5;
        m.point = {(i + s[0] - 0.25) * pitch + jitter(rng), (j + s[1] - 0.25) * pitch + jitter(rng), 0};
        m.force = {0, 0, -force};
        m.contact_radius = radius;
        impacts.push_back(m);
      }
  AbaqusExportOptions<double> options;
  options.separation_m = 0.45e-3;
  options.initial_increment = 0.25;

  const auto dir = std::filesystem::temp_directory_path() /
                   ("peendem_test_calculix_" + std::to_string(::getpid()));
  const CalculixRun<double> run = run_calculix(dir, model, impacts, options);
  REQUIRE(run.ran);
  REQUIRE(run.completed);
  CHECK(run.deck.groups.size() == 4);
  MESSAGE("ccx: " << impacts.size() << " impacts, " << run.deck.steps() << " steps, "
                  << model.mesh.elements.size() << " elements, " << run.wall_seconds << " s");

  const auto& profile = run.profile;
  REQUIRE(profile.size() == 8);  // one row per element layer
  const double load_radius = run.deck.load_radii.front();
  std::ostringstream table;
  write_residual_stress_csv(table, profile);
  MESSAGE(table.str());
  std::size_t shallow = 0;
  for (std::size_t k = 0; k < profile.size(); ++k) {
    if (k > 0) CHECK(profile[k].depth_m > profile[k - 1].depth_m);
    if (profile[k].depth_m >= load_radius) continue;
    ++shallow;  // within one load radius of the face: compressive
    CHECK(profile[k].s11_pa < 0);
    CHECK(profile[k].s22_pa < 0);
  }
  CHECK(shallow >= 2);
  // Deeper down the profile turns tensile, balancing the compressive layer.
  CHECK(profile.back().s11_pa > 0);
  CHECK(profile.back().s22_pa > 0);
  for (const auto& p : profile)
    if (p.s11_pa > 0) CHECK(p.depth_m > 2 * load_radius);

  std::ifstream csv(run.csv);
  std::string header;
  std::getline(csv, header);
  CHECK(header == "depth_m,s11_Pa,s22_Pa");
  std::size_t rows = 0;
  for (std::string line; std::getline(csv, line);) rows += !line.empty();
  CHECK(rows == profile.size());
  std::filesystem::remove_all(dir);
#endif
}
