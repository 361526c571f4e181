// Tests of core/threads.hpp: the chunks cover every index once, require_threads names the
// setting, and a scene large enough to split its passes over threads (SceneSettings::threads)
// gives bit for bit the state, the energy ledger and the contact records of one thread.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <type_traits>
#include <vector>

#include "peendem/contact/contact_law.hpp"
#include "peendem/core/threads.hpp"
#include "peendem/core/time_step.hpp"
#include "peendem/emit/shot_list.hpp"
#include "peendem/restitution/fixed.hpp"
#include "peendem/scene/simulation.hpp"
#include "peendem/spatial/cell_list.hpp"
#include "support/invalid_argument.hpp"
#include "support/scene_shots.hpp"

using namespace peendem;
using V3 = Eigen::Vector3d;
using Law = ContactLaw<HertzNormal, ExactRestitution, MindlinTangential>;

TEST_CASE("for_chunks: every index once, in contiguous chunks; small ranges in one call") {
  for (const int threads : {1, 2, 3, 8}) {
    for (const std::size_t n : {std::size_t(0), std::size_t(5), std::size_t(1000)}) {
      std::vector<int> seen(n, 0);
      std::vector<unsigned char> chunk_starts(n + 1, 0);
      for_chunks(threads, n, 4, [&](std::size_t begin, std::size_t end) {
        chunk_starts[begin] = 1;  // distinct chunks start at distinct indices
        for (std::size_t k = begin; k < end; ++k) ++seen[k];
      });
      for (std::size_t k = 0; k < n; ++k) CHECK(seen[k] == 1);
      std::size_t chunks = 0;
      for (const unsigned char s : chunk_starts) chunks += s;
      const bool split = openmp_enabled && threads > 1 && n >= 8;
      CHECK(chunks == (split ? std::size_t(threads) : std::size_t(1)));
      CHECK(chunk_count(threads, n, 4) == chunks);
    }
  }
  // At least min_per_thread indices a chunk: 20 indices of at least 4 make at most 5 chunks.
  CHECK(chunk_count(8, 20, 4) == (openmp_enabled ? 5u : 1u));
  CHECK(chunk_count(2, 7, 4) == 1u);
}

TEST_CASE("for_numbered_chunks: chunk c of the count covers [n c / count, n (c + 1) / count)") {
  const std::size_t n = 1001, count = chunk_count(3, n, 10);
  std::vector<std::size_t> begins(count, n + 1), ends(count, n + 1);
  for_numbered_chunks(3, n, 10, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    begins[chunk] = begin;
    ends[chunk] = end;
  });
  for (std::size_t c = 0; c < count; ++c) {
    CHECK(begins[c] == n * c / count);
    CHECK(ends[c] == n * (c + 1) / count);
  }
}

TEST_CASE("require_threads: 1 .. 1024, above 1 only with OpenMP; the message names the setting") {
  CHECK_NOTHROW(require_threads("threads", 1));
  using peendem_test::parameter_of;
  CHECK(parameter_of([] { require_threads("threads", 0); }) == "threads");
  CHECK(parameter_of([] { require_threads("threads", 1025); }) == "threads");
  if (openmp_enabled) CHECK_NOTHROW(require_threads("threads", 2));
  else CHECK(parameter_of([] { require_threads("threads", 2); }) == "threads");
  SceneSettings<double> s;
  s.time_step = 1e-8;
  s.threads = 0;
  CHECK(parameter_of([&] {
          Simulation sim(s, Law{}, FixedRestitution<double>(0.4), HashedCellList<double>(5e-5),
                         ShotList<double>({}));
        }) == "threads");
}

namespace {

/// Records every ended shot-shot episode.
struct CollisionRecorder {
  std::vector<ShotCollision<double>> collisions;
  void on_shot_collision(const ShotCollision<double>& c) { collisions.push_back(c); }
};

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

/// A jittered face-centred cubic bed of n shots (nearest neighbours at contact, about half of
/// them overlapping by ~1 um) on the plane z = 0, under gravity, stepped `steps` times.
auto run_bed(std::size_t n, int threads, std::uint64_t steps) {
  const double r = peendem_test::shot_radius;
  const double cube = 2 * r * std::sqrt(2.0);
  std::size_t cells = 1;
  while (4 * cells * cells * cells < n) ++cells;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  SceneSettings<double> s;
  s.time_step = 0.2 * rayleigh_time_step(r, Material<double>::steel());
  s.shot_target_friction = s.shot_shot_friction = 0.3;
  s.gravity = V3(0, 0, -9.81);
  s.domain_lower = V3(-0.01, -0.01, -0.005);
  s.domain_upper = V3(cube * double(cells) + 0.01, cube * double(cells) + 0.01, 0.05);
  s.target = Plane<double>(V3::Zero(), V3::UnitZ());
  s.threads = threads;
  Simulation sim(s, Law{}, FixedRestitution<double>(0.4), HashedCellList<double>(5e-5),
                 ShotList<double>({}), CollisionRecorder{});
  for (std::size_t iz = 0; sim.particles().size() < n; ++iz)
    for (std::size_t iy = 0; iy < cells && sim.particles().size() < n; ++iy)
      for (std::size_t ix = 0; ix < cells && sim.particles().size() < n; ++ix)
        for (int b = 0; b < 4 && sim.particles().size() < n; ++b) {
          ParticleInit<double> p;
          p.position = V3(cube * (double(ix) + basis[b][0]), cube * (double(iy) + basis[b][1]),
                          r * 0.995 + cube * (double(iz) + basis[b][2])) +
                       0.004 * r * V3(u(rng), u(rng), u(rng));
          p.velocity = 0.05 * V3(u(rng), u(rng), u(rng));
          p.angular_velocity = 50.0 * V3(u(rng), u(rng), u(rng));
          p.radius = r;
          p.mass = peendem_test::shot_mass;
          sim.particles().add(p);
        }
  std::size_t most_contacts = 0;
  for (std::uint64_t k = 0; k < steps; ++k) {
    sim.step();
    most_contacts = std::max(most_contacts, sim.open_shot_contacts());
  }
  return std::pair(std::move(sim), most_contacts);
}

}  // namespace

TEST_CASE("a bed of 34000 shots: 2 threads give the state and records of 1, bit for bit") {
  if (!openmp_enabled) return;  // (the settings test above checks that 2 is refused)
  // 34000 shots: enough for every pass to split in 2 (Simulation::min_per_thread shots,
  // contacts and episodes a thread, min_candidates_per_thread candidate pairs).
  const std::size_t n = 34000;
  const std::uint64_t steps = 20;
  auto [one, contacts_one] = run_bed(n, 1, steps);
  auto [two, contacts_two] = run_bed(n, 2, steps);
  using Sim = std::remove_cvref_t<decltype(one)>;
  REQUIRE(n >= 2 * Sim::min_per_thread);
  REQUIRE(contacts_one >= 2 * Sim::min_per_thread);
  REQUIRE(one.pair_source().pairs().size() >= 2 * Sim::min_candidates_per_thread);
  CHECK(contacts_two == contacts_one);
  const auto& a = one.particles();
  const auto& b = two.particles();
  REQUIRE(a.size() == n);
  REQUIRE(b.size() == n);
  std::size_t differing = 0;
  for (std::size_t i = 0; i < n; ++i) {
    bool same = a.id(i) == b.id(i);
    for (int c = 0; c < 3; ++c)
      same = same && same_bits(a.position[i][c], b.position[i][c]) &&
             same_bits(a.velocity[i][c], b.velocity[i][c]) &&
             same_bits(a.angular_velocity[i][c], b.angular_velocity[i][c]);
    differing += !same;
  }
  CHECK(differing == 0);
  CHECK(same_bits(one.energy().shot_shot_work, two.energy().shot_shot_work));
  CHECK(same_bits(one.energy().shot_target_work, two.energy().shot_target_work));
  CHECK(same_bits(one.energy().gravity_work, two.energy().gravity_work));
  // (positive: the overlaps the bed starts with push the shots apart)
  CHECK(std::abs(one.energy().shot_shot_work) > 0);
  CHECK(same_bits(one.kinetic_energy(), two.kinetic_energy()));
  const auto& ca = one.observer<CollisionRecorder>().collisions;
  const auto& cb = two.observer<CollisionRecorder>().collisions;
  REQUIRE(ca.size() == cb.size());
  CHECK(ca.size() > 100);
  std::size_t differing_records = 0;
  for (std::size_t k = 0; k < ca.size(); ++k)
    differing_records += !(ca[k].id_a == cb[k].id_a && ca[k].id_b == cb[k].id_b &&
                           same_bits(ca[k].peak_normal_force, cb[k].peak_normal_force) &&
                           same_bits(ca[k].energy_loss, cb[k].energy_loss) &&
                           same_bits(ca[k].normal_speed, cb[k].normal_speed));
  CHECK(differing_records == 0);
}
