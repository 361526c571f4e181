// HashedCellList against brute force O(N^2); the Verlet guarantee; particle set changes; pair
// history mapping; determinism; NoPairs; large builds against closed-form pair counts.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <type_traits>
#include <utility>
#include <vector>

#include "peendem/spatial/cell_list.hpp"
#include "peendem/spatial/no_pairs.hpp"

using peendem::HashedCellList;
using peendem::NoPairs;
using peendem::PairKey;
using peendem::ParticleStore;

namespace peendem::detail {
struct HashedCellListTestAccess {
  template <class T>
  static void set_key_bit_budget(HashedCellList<T>& list, int bits) {
    list.key_bit_budget_ = bits;
  }
  template <class T>
  static void forbid_dense_grid(HashedCellList<T>& list) {
    list.allow_dense_ = false;
  }
  template <class T>
  static void forbid_all_pairs(HashedCellList<T>& list) {
    list.allow_all_pairs_ = false;
  }
  template <class T>
  static void forbid_sweep(HashedCellList<T>& list) {
    list.allow_sweep_ = false;
  }
};
}  // namespace peendem::detail

namespace {

template <class T>
using V3 = Eigen::Matrix<T, 3, 1>;

template <class T>
peendem::ParticleInit<T> sphere(const V3<T>& position, T radius) {
  peendem::ParticleInit<T> p;
  p.position = position;
  p.radius = radius;
  p.mass = T(1e-6);
  return p;
}

/// N particles uniform in the cube [lo, lo + side]^3, radii uniform in [r_min, r_max].
template <class T>
void add_cloud(ParticleStore<T>& store, std::mt19937_64& rng, std::size_t n, double lo,
               double side, double r_min, double r_max) {
  std::uniform_real_distribution<double> coord(lo, lo + side), rad(r_min, r_max);
  for (std::size_t i = 0; i < n; ++i) {
    const double x = coord(rng), y = coord(rng), z = coord(rng);
    store.add(sphere<T>(V3<T>(T(x), T(y), T(z)), T(rad(rng))));
  }
}

template <class T>
double distance(const ParticleStore<T>& s, std::size_t i, std::size_t j) {
  const double dx = double(s.position.x()[i]) - double(s.position.x()[j]);
  const double dy = double(s.position.y()[i]) - double(s.position.y()[j]);
  const double dz = double(s.position.z()[i]) - double(s.position.z()[j]);
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

template <class T>
double cutoff(const ParticleStore<T>& s, std::size_t i, std::size_t j, double skin) {
  return double(s.radius(i)) + double(s.radius(j)) + skin;
}

// Pairs whose distance is within this relative band of the cutoff may go either way: the list
// tests in T, brute force in double.
template <class T>
constexpr double ambiguity = 64 * std::numeric_limits<T>::epsilon();

/// The list is sorted i-major, each pair once (i < j < n), and no pair is farther apart than
/// the cutoff with `skin`.
template <class T>
void check_i_major_within(const HashedCellList<T>& list, const ParticleStore<T>& s, double skin) {
  const auto pairs = list.pairs();
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    REQUIRE(pairs.first(k) < pairs.second(k));
    REQUIRE(pairs.second(k) < s.size());
    if (k > 0)
      REQUIRE(std::pair(pairs.first(k - 1), pairs.second(k - 1)) <
              std::pair(pairs.first(k), pairs.second(k)));
    CHECK(distance(s, pairs.first(k), pairs.second(k)) <
          cutoff(s, pairs.first(k), pairs.second(k), skin) * (1 + ambiguity<T>));
  }
}

/// previous_pair_index() maps every pair to its index in `old_keys` by particle ids, or to
/// no_previous_pair; returns the counts of carried and fresh pairs.
template <class T>
std::pair<std::size_t, std::size_t> check_previous_index(const HashedCellList<T>& list,
                                                         const ParticleStore<T>& s,
                                                         const std::vector<PairKey>& old_keys) {
  std::map<PairKey, std::uint32_t> old_index;
  for (std::uint32_t k = 0; k < old_keys.size(); ++k) old_index[old_keys[k]] = k;
  const auto map = list.previous_pair_index();
  REQUIRE(map.size() == list.pairs().size());
  std::size_t carried = 0, fresh = 0;
  for (std::size_t k = 0; k < map.size(); ++k) {
    const PairKey key =
        peendem::make_pair_key(s.id(list.pairs().first(k)), s.id(list.pairs().second(k)));
    CHECK(list.pair_key(k) == key);
    const auto it = old_index.find(key);
    CHECK(map[k] == (it == old_index.end() ? peendem::no_previous_pair : it->second));
    (map[k] == peendem::no_previous_pair ? fresh : carried) += 1;
  }
  return {carried, fresh};
}

/// The list is sorted i-major without duplicates, contains every pair clearly inside the cutoff
/// and no pair clearly outside. Returns the number of pairs clearly inside.
template <class T>
std::size_t check_against_brute_force(const HashedCellList<T>& list, const ParticleStore<T>& s) {
  const double skin = double(list.skin());
  check_i_major_within(list, s, skin);
  const auto pairs = list.pairs();
  std::vector<std::pair<std::uint32_t, std::uint32_t>> listed;
  for (std::size_t k = 0; k < pairs.size(); ++k) listed.emplace_back(pairs.first(k), pairs.second(k));
  std::size_t inside = 0, missing = 0;
  for (std::uint32_t i = 0; i < s.size(); ++i)
    for (std::uint32_t j = i + 1; j < s.size(); ++j)
      if (distance(s, i, j) < cutoff(s, i, j, skin) * (1 - ambiguity<T>)) {
        ++inside;
        if (!std::binary_search(listed.begin(), listed.end(), std::pair(i, j))) ++missing;
      }
  CHECK(missing == 0);
  // Row offsets agree with the list.
  const auto rows = list.row_offsets();
  REQUIRE(rows.size() == s.size() + 1);
  CHECK(rows.back() == pairs.size());
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t k = rows[i]; k < rows[i + 1]; ++k) CHECK(pairs.first(k) == i);
  return inside;
}

/// The index k of pair (i, j), i < j, in the list, or pairs().size() if it is not listed.
template <class T>
std::size_t pair_index(const HashedCellList<T>& list, std::uint32_t i, std::uint32_t j) {
  for (std::size_t k = list.row_offsets()[i]; k < list.row_offsets()[i + 1]; ++k)
    if (list.pairs().second(k) == j) return k;
  return list.pairs().size();
}
template <class T>
bool listed(const HashedCellList<T>& list, std::uint32_t i, std::uint32_t j) {
  return pair_index(list, i, j) < list.pairs().size();
}

/// Adds n particles of a jet to the store: a cloud flying at -100 m/s along z, each with its
/// own +-8 m/s on every axis, or with `slow_most` nine in ten with +-1 m/s only.
template <class T>
void add_jet(ParticleStore<T>& store, std::mt19937_64& rng, std::size_t n, bool slow_most) {
  add_cloud(store, rng, n, -0.004, 0.008, 0.2e-3, 0.4e-3);
  std::uniform_real_distribution<double> jitter(-8, 8);
  for (std::size_t i = store.size() - n; i < store.size(); ++i) {
    V3<double> v;
    for (int a = 0; a < 3; ++a) v[a] = jitter(rng);  // one draw per statement
    if (slow_most && i % 10 != 0) v /= 8;
    v.z() -= 100;
    store.velocity.set(i, v.cast<T>());
  }
}
/// The largest speed (m/s) of the store's particles relative to a frame moving at u.
template <class T>
double fastest_in_frame(const ParticleStore<T>& store, const std::array<T, 3>& u) {
  double most = 0;
  for (std::size_t i = 0; i < store.size(); ++i) {
    const V3<T> v = store.velocity[i];
    most = std::max(most, (v.template cast<double>() - V3<double>(u[0], u[1], u[2])).norm());
  }
  return most;
}
/// Every particle moves by dt times its velocity.
template <class T>
void drift_all(ParticleStore<T>& store, double dt) {
  T* x[3] = {store.position.x(), store.position.y(), store.position.z()};
  for (int a = 0; a < 3; ++a)
    for (std::size_t i = 0; i < store.size(); ++i)
      x[a][i] += T(dt) * store.velocity.component(a)[i];
}

struct CloudCase {
  const char* name;
  std::size_t n;
  double lo, side, r_min, r_max, skin;
  bool dense_grid;  // which key layout the build should choose
};

// Mean candidate count per particle ~ n/side^3 * 4/3 pi (2 r + skin)^3: ~0.1, ~6, ~40.
// The sparse case's box of cells is too large for the dense layout; the others use it.
const CloudCase cloud_cases[] = {
    {"sparse, monodisperse", 2000, -0.1, 0.2, 1e-3, 1e-3, 2e-4, false},
    {"medium, polydisperse 1:5", 2000, -0.05, 0.022, 0.3e-3, 1.5e-3, 2e-4, true},
    {"dense, negative corner", 1200, -7.0, 0.008, 0.5e-3, 1e-3, 1e-4, true},
    {"zero skin", 1500, -0.02, 0.03, 0.5e-3, 1.5e-3, 0, true},
};

}  // namespace

TEST_CASE("constructor validates skin and cell size") {
  const double nan = std::nan("");
  const double inf = std::numeric_limits<double>::infinity();
  for (double bad : {-1e-3, nan, inf}) {
    CHECK_THROWS_AS(HashedCellList<double>{bad}, peendem::invalid_argument);
    try {
      HashedCellList<double> list(bad);
    } catch (const peendem::invalid_argument& e) {
      CHECK(e.parameter() == "skin");
    }
  }
  for (double bad : {0.0, -1.0, nan, inf}) {
    try {
      HashedCellList<double> list(1e-4, bad);
      FAIL("no throw");
    } catch (const peendem::invalid_argument& e) {
      CHECK(e.parameter() == "cell_size");
    }
  }
  CHECK_NOTHROW(HashedCellList<double>(0.0));
  CHECK_NOTHROW(HashedCellList<float>(1e-4f, 1e-3f));
}

TEST_CASE_TEMPLATE("random clouds match brute force", T, double, float) {
  for (const auto& c : cloud_cases) {
    CAPTURE(c.name);
    std::mt19937_64 rng(7);
    ParticleStore<T> store;
    add_cloud(store, rng, c.n, c.lo, c.side, c.r_min, c.r_max);
    HashedCellList<T> list{T(c.skin)}, sparse{T(c.skin)};
    peendem::detail::HashedCellListTestAccess::forbid_dense_grid(sparse);
    CHECK(list.update(store));
    CHECK(sparse.update(store));
    CHECK_FALSE(sparse.last_build().dense_grid);
    CHECK(list.last_build().dense_grid == c.dense_grid);
    CHECK_FALSE(list.last_build().swept);  // ~2 n / slabs > sweep_window_limit: the cells
    const std::size_t inside = check_against_brute_force(list, store);
    CHECK(inside > 0);
    // Both key layouts give the same list.
    REQUIRE(sparse.pairs().size() == list.pairs().size());
    CHECK(std::equal(list.pairs().first_data(), list.pairs().first_data() + list.pairs().size(),
                     sparse.pairs().first_data()));
    CHECK(std::equal(list.pairs().second_data(), list.pairs().second_data() + list.pairs().size(),
                     sparse.pairs().second_data()));
    const double r_max = *std::max_element(store.radius(), store.radius() + store.size());
    CHECK(list.last_build().cell_size >= 2 * r_max + c.skin);
  }
}

TEST_CASE_TEMPLATE("very spread clouds: far clusters and loners, renumbered axes", T, double,
                   float) {
  std::mt19937_64 rng(11);
  ParticleStore<T> store;
  std::uniform_real_distribution<double> far(-1e5, 1e5);
  for (int cluster = 0; cluster < 40; ++cluster)
    add_cloud(store, rng, 50, far(rng), 5e-3, 0.2e-3, 0.6e-3);
  add_cloud(store, rng, 300, -1e6, 2e6, 0.2e-3, 0.6e-3);
  HashedCellList<T> list{T(1e-4)};
  peendem::detail::HashedCellListTestAccess::forbid_sweep(list);  // the renumbering is tested
  list.update(store);
  check_against_brute_force(list, store);
  CHECK(list.pairs().size() > 0);
  CHECK(list.last_build().occupied_cells > 300);
  CHECK(list.last_build().compressed_axes > 0);  // 2e9 cells per axis do not fit 64-bit keys
  CHECK(list.last_build().key_bits <= 64);
  CHECK(list.last_build().merged_bits == 0);
  CHECK_FALSE(list.last_build().dense_grid);
}

TEST_CASE("keys too narrow even after renumbering: merged cells still find every pair") {
  // The merging path is reached in production only beyond ~1e6 widely spread particles; a
  // lowered key budget reaches it here.
  for (int budget : {6, 9, 14, 20}) {
    CAPTURE(budget);
    std::mt19937_64 rng(29);
    ParticleStore<double> store;
    add_cloud(store, rng, 1500, -0.02, 0.03, 0.4e-3, 1e-3);
    add_cloud(store, rng, 100, -1e3, 2e3, 0.4e-3, 1e-3);
    HashedCellList<double> list(1e-4);
    peendem::detail::HashedCellListTestAccess::set_key_bit_budget(list, budget);
    list.update(store);
    CHECK(list.last_build().merged_bits > 0);
    CHECK(list.last_build().key_bits <= budget);
    CHECK(check_against_brute_force(list, store) > 0);
  }
}

TEST_CASE("a requested cell size is a lower bound: small is raised, large is kept") {
  std::mt19937_64 rng(3);
  ParticleStore<double> store;
  add_cloud(store, rng, 1500, -0.01, 0.03, 0.3e-3, 1e-3);
  HashedCellList<double> small(1e-4, 1e-9), large(1e-4, 1e-2);
  small.update(store);
  large.update(store);
  const double r_max = *std::max_element(store.radius(), store.radius() + store.size());
  CHECK(small.last_build().cell_size >= 2 * r_max + 1e-4);
  CHECK(large.last_build().cell_size == doctest::Approx(1e-2).epsilon(1e-9).scale(0));
  check_against_brute_force(small, store);
  check_against_brute_force(large, store);
  CHECK(small.pairs().size() == large.pairs().size());
}

TEST_CASE_TEMPLATE("a stream of shots and a few spread particles take the sweep: the cell search's list",
                   T, double, float) {
  // A jet like the paper's: ~200 shots of R = 0.29 mm in an 8 mm x 20 mm cylinder, some of
  // them in contact; and 40 particles spread over a metre with a few close pairs.
  const double r = 0.29e-3, skin = 2 * r;
  for (int scene = 0; scene < 2; ++scene) {
    CAPTURE(scene);
    std::mt19937_64 rng(41 + scene);
    ParticleStore<T> store;
    std::uniform_real_distribution<double> unit(0, 1);
    if (scene == 0) {
      for (int i = 0; i < 200; ++i) {
        const double a = 2 * std::numbers::pi * unit(rng), rho = 4e-3 * std::sqrt(unit(rng));
        const double z = 20e-3 * unit(rng);
        store.add(sphere<T>(V3<T>(T(rho * std::cos(a)), T(rho * std::sin(a)), T(z)), T(r)));
      }
    } else {
      for (int i = 0; i < 20; ++i) {
        const V3<double> c(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5);
        store.add(sphere<T>(c.cast<T>(), T(r)));
        store.add(sphere<T>((c + V3<double>(1.5 * r, 0.5 * r, 0)).cast<T>(), T(r)));
      }
    }
    HashedCellList<T> list{T(skin)}, cells{T(skin)};
    peendem::detail::HashedCellListTestAccess::forbid_sweep(cells);
    REQUIRE(list.update(store));
    REQUIRE(cells.update(store));
    CHECK(list.last_build().swept);
    CHECK_FALSE(cells.last_build().swept);
    CHECK(check_against_brute_force(list, store) > 0);
    // Equal radii: the same test on the same pairs, so the same list, in the same order.
    REQUIRE(list.pairs().size() == cells.pairs().size());
    CHECK(std::equal(list.pairs().first_data(), list.pairs().first_data() + list.pairs().size(),
                     cells.pairs().first_data()));
    CHECK(std::equal(list.pairs().second_data(), list.pairs().second_data() + list.pairs().size(),
                     cells.pairs().second_data()));
    if (scene == 1) CHECK(list.pairs().size() == 20);
  }
}

TEST_CASE_TEMPLATE("a travel bound skips the measurement, never a rebuild or repair", T, double,
                   float) {
  // 300 particles random-walk with steps of at most 0.02 skin; now and then one is added or
  // removed. One list is told the true largest step, one a bound 10x too large, one nothing:
  // all three rebuild and repair at the same calls and hold the same list, and the bound
  // spares most measurements.
  std::mt19937_64 rng(17);
  const double skin = 2e-4;
  ParticleStore<T> store;
  add_cloud(store, rng, 300, -0.004, 0.008, 0.2e-3, 0.4e-3);
  HashedCellList<T> told{T(skin)}, loose{T(skin)}, measured{T(skin)};
  std::uniform_real_distribution<double> unit(-1, 1);
  std::size_t calls = 0, changes = 0;
  for (int step = 0; step < 1500; ++step) {
    CAPTURE(step);
    double largest = 0;
    for (std::size_t i = 0; i < store.size(); ++i) {
      V3<double> d;
      for (int a = 0; a < 3; ++a) d[a] = unit(rng) * 0.02 * skin / std::sqrt(3.0);
      const V3<T> before = store.position[i];
      store.position[i] += d.cast<T>();
      largest = std::max(largest, double((V3<T>(store.position[i]) - before).norm()));
    }
    if (step % 97 == 50) add_cloud(store, rng, 1, -0.004, 0.008, 0.2e-3, 0.4e-3);
    if (step % 89 == 30) store.remove_at(std::size_t(step) % store.size());
    const T bound = T(largest * (1 + 1e-6));
    const bool a = told.update(store, bound), b = loose.update(store, T(10) * bound),
               c = measured.update(store);
    ++calls;
    changes += c;
    REQUIRE(a == c);
    REQUIRE(b == c);
    if (c) {
      REQUIRE(told.pairs().size() == measured.pairs().size());
      CHECK(std::equal(told.pairs().second_data(),
                       told.pairs().second_data() + told.pairs().size(),
                       measured.pairs().second_data()));
    }
  }
  // The Verlet guarantee holds on the bound: every pair touching now is listed.
  std::size_t touching = 0;
  for (std::uint32_t i = 0; i < store.size(); ++i)
    for (std::uint32_t j = i + 1; j < store.size(); ++j) {
      if (!(distance(store, i, j) < cutoff(store, i, j, 0.0))) continue;
      ++touching;
      CHECK(listed(told, i, j));
    }
  CHECK(touching > 0);
  CHECK(told.rebuild_count() == measured.rebuild_count());
  CHECK(told.repair_count() == measured.repair_count());
  CHECK(changes > 20);
  CHECK(measured.measurement_count() > calls - 2 * changes - 1);
  // Half the skin takes >= 25 steps of 0.02 skin: a measurement per rebuild, not per step.
  CHECK(told.measurement_count() * 5 < measured.measurement_count());
  CHECK(loose.measurement_count() < measured.measurement_count());
  // A NaN bound measures.
  const std::size_t before = told.measurement_count();
  CHECK_FALSE(told.update(store, std::numeric_limits<T>::quiet_NaN()));
  CHECK(told.measurement_count() == before + 1);
}

TEST_CASE_TEMPLATE("a moving frame: a jet flying together rebuilds rarely, every contact listed",
                   T, double, float) {
  // 200 particles fly straight at -100 m/s along z, each with its own +-8 m/s on every axis
  // (they pass through each other: contacts form and end); now and then one is added or
  // removed. One list measures in its moving frame, told each step's bound on the moves in
  // that frame; one at rest, told the bound on the moves; one measures at every step. All
  // three list every pair touching at every step, and name it among their possible contacts
  // (which skip most of the list); the moving frame rebuilds far less often.
  std::mt19937_64 rng(29);
  const double skin = 2e-4, dt = 2e-7;
  ParticleStore<T> store;
  const auto add = [&](std::size_t n) { add_jet(store, rng, n, false); };
  add(200);
  HashedCellList<T> moving{T(skin)}, still{T(skin)}, measured{T(skin)};
  // The largest speed (m/s) relative to a frame, and the drift's rounding (16 eps of the
  // largest coordinate the run reaches, ~0.04 m).
  const auto fastest = [&](const std::array<T, 3>& u) { return fastest_in_frame(store, u); };
  const double rounding = 16 * std::numeric_limits<T>::epsilon() * 0.05;
  std::size_t touching = 0, missing = 0, stale = 0, unnamed = 0, named = 0, candidates = 0;
  // Right after a build, with no move since, only the pairs touching then may touch.
  std::size_t builds_seen = 0, named_after_build = 0, touching_after_build = 0;
  std::vector<std::uint8_t> possible[3];
  for (int step = 0; step < 1500; ++step) {
    CAPTURE(step);
    const T moving_bound = T(dt * fastest(moving.frame_velocity()) * (1 + 1e-6) + rounding);
    const T still_bound = T(dt * fastest({}) * (1 + 1e-6) + rounding);
    drift_all(store, dt);
    if (step % 97 == 50) add(1);
    if (step % 89 == 30) store.remove_at(std::size_t(step) % store.size());
    moving.update(store, moving_bound, T(dt));
    const bool b = still.update(store, still_bound), c = measured.update(store);
    REQUIRE(b == c);  // at rest, the bound only spares measurements
    // Whether the list was kept, repaired or rebuilt, it is current: every move (in its frame)
    // within skin/2 of the reference.
    stale += moving.needs_rebuild(store) + still.needs_rebuild(store);
    const HashedCellList<T>* lists[3] = {&moving, &still, &measured};
    const std::size_t named_before = named;
    const bool just_built = moving.rebuild_count() > builds_seen;
    builds_seen = moving.rebuild_count();
    for (int l = 0; l < 3; ++l) {
      possible[l].assign(lists[l]->pairs().size(), 0);
      std::size_t next = 0;  // the smallest index the next visit may have
      bool ascending = true;
      lists[l]->for_each_possible_contact([&](std::size_t k) {
        ascending = ascending && k >= next;
        next = k + 1;
        possible[l].at(k) = 1;
        ++named;
      });
      CHECK(ascending);
      candidates += lists[l]->pairs().size();
      if (l == 0 && just_built) named_after_build += named - named_before;
    }
    const auto named_by = [&](int l, std::uint32_t i, std::uint32_t j) {
      const std::size_t k = pair_index(*lists[l], i, j);
      return k < possible[l].size() && possible[l][k] != 0;
    };
    for (std::uint32_t i = 0; i < store.size(); ++i)
      for (std::uint32_t j = i + 1; j < store.size(); ++j) {
        if (!(distance(store, i, j) < cutoff(store, i, j, 0.0))) continue;
        ++touching;
        missing += !listed(moving, i, j) + !listed(still, i, j) + !listed(measured, i, j);
        unnamed += !named_by(0, i, j) + !named_by(1, i, j) + !named_by(2, i, j);
        touching_after_build += just_built;
      }
  }
  CHECK(touching > 100);
  CHECK(missing == 0);
  CHECK(stale == 0);
  CHECK(unnamed == 0);
  CHECK(named < candidates);
  CHECK(touching_after_build > 0);
  // (Allowing one more per build: a pair just apart within the roundings' margin.)
  CHECK(named_after_build <= touching_after_build + builds_seen);
  // The frame moves with the jet, within its spread; the list at rest has none.
  const auto u = moving.frame_velocity();
  CHECK(std::abs(double(u[2]) + 100) < 8);
  CHECK(std::abs(double(u[0])) < 8);
  CHECK(still.frame_velocity() == std::array<T, 3>{});
  // In the frame the particles move at most ~14 m/s instead of ~114: about 8x fewer builds.
  CAPTURE(moving.rebuild_count());
  CAPTURE(still.rebuild_count());
  CHECK(still.rebuild_count() == measured.rebuild_count());
  CHECK(moving.rebuild_count() * 4 < still.rebuild_count());
  CHECK(moving.repair_count() > 20);
}

TEST_CASE_TEMPLATE("revisits: a pair found apart is skipped until the moves could close it",
                   T, double, float) {
  // 200 particles fly at -100 m/s along z, most with +-1 m/s on every axis, one in ten with
  // +-8 (which sets the bound, as the fastest shots of a jet do); now and then one is added or
  // removed (repairs), and every 211th update gives no bound. Two lists in the moving frame:
  // one visits its possible contacts as before, one is also told which of them touch. The
  // second names every pair touching at every step, ascending, and visits the pairs apart
  // several times less often.
  std::mt19937_64 rng(31);
  const double skin = 4e-4, dt = 2e-7;
  ParticleStore<T> store;
  const auto add = [&](std::size_t n) { add_jet(store, rng, n, true); };
  add(200);
  HashedCellList<T> plain{T(skin)}, told{T(skin)};
  const double rounding = 16 * std::numeric_limits<T>::epsilon() * 0.05;
  const auto bound = [&](const HashedCellList<T>& list) {
    return T(dt * fastest_in_frame(store, list.frame_velocity()) * (1 + 1e-6) + rounding);
  };
  std::size_t touching = 0, unnamed = 0, plain_visits = 0, told_visits = 0;
  bool ascending = true;
  std::vector<std::uint8_t> named;
  for (int step = 0; step < 1500; ++step) {
    CAPTURE(step);
    const T plain_bound = bound(plain), told_bound = bound(told);
    drift_all(store, dt);
    if (step % 97 == 50) add(1);
    if (step % 89 == 30) store.remove_at(std::size_t(step) % store.size());
    plain.update(store, plain_bound, T(dt));
    if (step % 211 == 100)  // no bound: the revisits are forgotten
      told.update(store, std::numeric_limits<T>::infinity(), T(dt));
    else
      told.update(store, told_bound, T(dt));
    plain.for_each_possible_contact([&](std::size_t) { ++plain_visits; });
    const auto view = told.pairs();
    named.assign(view.size(), 0);
    std::size_t next = 0;
    told.for_each_possible_contact(store, [&](std::size_t k) {
      ascending = ascending && k >= next;
      next = k + 1;
      ++told_visits;
      named.at(k) = 1;
      const std::uint32_t i = view.first(k), j = view.second(k);
      return distance(store, i, j) < cutoff(store, i, j, 0.0);
    });
    for (std::uint32_t i = 0; i < store.size(); ++i)
      for (std::uint32_t j = i + 1; j < store.size(); ++j) {
        if (!(distance(store, i, j) < cutoff(store, i, j, 0.0))) continue;
        ++touching;
        const std::size_t k = pair_index(told, i, j);
        unnamed += !(k < named.size() && named[k] != 0);
      }
  }
  CHECK(touching > 100);
  CHECK(unnamed == 0);
  CHECK(ascending);
  CAPTURE(plain_visits);
  CAPTURE(told_visits);
  CAPTURE(touching);
  // Both visit every touching pair at every step; of the visits to pairs apart, the second
  // list makes several times fewer (53,001 against 5,672 here, double).
  REQUIRE(told_visits >= touching);
  CHECK((told_visits - touching) * 5 < plain_visits - touching);
  // Two spheres 1 mm apart (radius 0.1 mm, gap 0.8 mm) closing at 200 m/s, each move bounded
  // by 300 m/s: 20 um of gap a step, 60 um of bound. The reference gap names the pair from
  // step 14 on (60 x 14 > 800 um); found apart there with 520 um left, it is skipped until the
  // bounds since add up to half of that (step 23), and so on, halving each time: 12 visits
  // instead of 31, and every step from the touch (step 41) on.
  ParticleStore<T> pair;
  pair.add(sphere<T>(V3<T>(T(0), T(0), T(0)), T(1e-4)));
  pair.add(sphere<T>(V3<T>(T(1e-3), T(0), T(0)), T(1e-4)));
  HashedCellList<T> two{T(4e-3)};
  two.update(pair);
  std::vector<int> visited;
  bool touch_missed = false;
  for (int s = 1; s < 45; ++s) {
    pair.position.set(0, V3<T>(T(s * 1e-5), T(0), T(0)));
    pair.position.set(1, V3<T>(T(1e-3 - s * 1e-5), T(0), T(0)));
    two.update(pair, T(3e-5 * (1 + 1e-6)));
    const bool touch = distance(pair, 0, 1) < cutoff(pair, 0, 1, 0.0);
    bool seen = false;
    two.for_each_possible_contact(pair, [&](std::size_t) {
      seen = true;
      return touch;
    });
    if (seen) visited.push_back(s);
    touch_missed = touch_missed || (touch && !seen);
  }
  CHECK(two.rebuild_count() == 1);
  CHECK_FALSE(touch_missed);
  REQUIRE(visited.size() >= 2);
  CHECK(visited[0] == 14);
  CHECK(visited[1] == 23);
  CHECK(visited.size() <= 13);
  CHECK(visited.back() == 44);

  // An update without a bound forgets the revisits: found apart after a bounded update, then
  // moved into contact in one jump, the pair is named at once and at the next bounded update.
  pair.position.set(0, V3<T>(T(5e-4), T(0), T(0)));
  pair.position.set(1, V3<T>(T(1e-3), T(0), T(0)));
  two.update(pair);
  two.update(pair, T(1e-9));
  int visits = 0;
  two.for_each_possible_contact(pair, [&](std::size_t) {
    ++visits;
    return false;
  });
  CHECK(visits == 1);  // (the measured move, 0.5 mm, names it by the reference gap)
  pair.position.set(1, V3<T>(T(6.5e-4), T(0), T(0)));
  two.update(pair);
  two.for_each_possible_contact(pair, [&](std::size_t) {
    ++visits;
    return true;
  });
  CHECK(visits == 2);
  two.update(pair, T(1e-9));
  two.for_each_possible_contact(pair, [&](std::size_t) {
    ++visits;
    return true;
  });
  CHECK(visits == 3);
  CHECK(two.rebuild_count() == 1);
}

TEST_CASE_TEMPLATE("searched in ranges: the same visits and revisits as one search", T, double,
                   float) {
  // Two lists over the jet of the revisits test, updated alike; one is searched in one call,
  // the other as the scene's threads search it: begin_possible_contacts(), then ranges cut
  // off the lane width. Both must visit the same pairs in the same order at every step, and
  // so keep the same revisit times (every 53rd update gives no bound: no revisits then).
  std::mt19937_64 rng(47);
  const double skin = 4e-4, dt = 2e-7;
  ParticleStore<T> store;
  add_jet(store, rng, 300, true);
  HashedCellList<T> whole{T(skin)}, split{T(skin)};
  const double rounding = 16 * std::numeric_limits<T>::epsilon() * 0.05;
  std::size_t visits = 0, differing_steps = 0;
  for (int step = 0; step < 400; ++step) {
    const T bound =
        T(dt * fastest_in_frame(store, whole.frame_velocity()) * (1 + 1e-6) + rounding);
    drift_all(store, dt);
    const T told = step % 53 == 20 ? std::numeric_limits<T>::infinity() : bound;
    whole.update(store, told, T(dt));
    split.update(store, told, T(dt));
    const auto view = whole.pairs();
    const auto touches = [&](std::size_t k) {
      const std::uint32_t i = view.first(k), j = view.second(k);
      return distance(store, i, j) < cutoff(store, i, j, 0.0);
    };
    std::vector<std::size_t> a, b;
    whole.for_each_possible_contact(store, [&](std::size_t k) {
      a.push_back(k);
      return touches(k);
    });
    split.begin_possible_contacts();
    const std::size_t n = split.pairs().size(), cut1 = n / 3 + 1, cut2 = 2 * n / 3 + 5;
    for (const auto [lo, hi] : {std::pair(std::size_t(0), std::min(cut1, n)),
                                std::pair(std::min(cut1, n), std::min(cut2, n)),
                                std::pair(std::min(cut2, n), n)})
      split.for_each_possible_contact_in(store, lo, hi, [&](std::size_t k) {
        b.push_back(k);
        return touches(k);
      });
    differing_steps += a != b;
    visits += a.size();
  }
  CHECK(differing_steps == 0);
  CHECK(visits > 1000);
}

TEST_CASE("a moving frame is never faster than rest: the frame a build chooses") {
  // Three particles at 100 m/s: the midpoint of their velocity box, (20, 10, 0) m/s, is
  // 120 m/s from the third; at rest none is faster than 100. The build keeps the frame at rest.
  const auto frame_of = [](std::initializer_list<V3<double>> velocities) {
    ParticleStore<double> store;
    double x = 0;
    for (const V3<double>& v : velocities) {
      store.add(sphere<double>(V3<double>(x, 0, 0), 1e-3));
      store.velocity.set(store.size() - 1, v);
      x += 0.01;
    }
    HashedCellList<double> list(1e-4);
    REQUIRE(list.update(store, 0.0, 1e-7));  // the first build, in a frame of its choice
    return list.frame_velocity();
  };
  using Frame = std::array<double, 3>;
  CHECK(frame_of({{100, 0, 0}, {0, 100, 0}, {-60, -80, 0}}) == Frame{});
  // Moving together, the frame follows: the box's midpoint.
  CHECK(frame_of({{100, 0, -90}, {0, 100, -110}, {-60, -80, -100}}) == Frame{20, 10, -100});
  // A velocity that is not a number leaves the frame at rest, not undefined.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK(frame_of({{nan, 0, -100}, {0, 0, -100}}) == Frame{});
}

TEST_CASE("particle-set stamps: a copy keeps its stamp, a change never repeats one") {
  std::mt19937_64 rng(23);
  ParticleStore<double> a, b;
  add_cloud(a, rng, 50, -0.002, 0.004, 0.2e-3, 0.4e-3);
  add_cloud(b, rng, 50, -0.002, 0.004, 0.2e-3, 0.4e-3);
  b.remove_at(3);
  add_cloud(b, rng, 1, -0.002, 0.004, 0.2e-3, 0.4e-3);  // 52 changes, as a would have...
  add_cloud(a, rng, 1, -0.002, 0.004, 0.2e-3, 0.4e-3);
  a.remove_at(0);                                        // ... after two more
  CHECK(a.size() == b.size());
  CHECK(a.changes() != b.changes());
  ParticleStore<double> c = b;
  CHECK(c.changes() == b.changes());
  // A list built on a, then a given b's particles (other ids, as many): a rebuild.
  HashedCellList<double> list(1e-4);
  REQUIRE(list.update(a));
  CHECK_FALSE(list.update(a));
  a = b;
  CHECK(list.update(a));
  HashedCellList<double> fresh(1e-4);
  fresh.update(b);
  REQUIRE(list.pairs().size() == fresh.pairs().size());
  CHECK(std::equal(list.pairs().second_data(), list.pairs().second_data() + list.pairs().size(),
                   fresh.pairs().second_data()));
}

TEST_CASE_TEMPLATE("Verlet guarantee: no rebuild below skin/2, every contact still listed", T,
                   double, float) {
  std::mt19937_64 rng(5);
  const double skin = 2e-4;
  ParticleStore<T> store;
  add_cloud(store, rng, 1500, -0.01, 0.025, 0.4e-3, 1e-3);
  HashedCellList<T> list{T(skin)};
  REQUIRE(list.update(store));
  CHECK(list.rebuild_count() == 1);
  CHECK_FALSE(list.update(store));

  auto contacts = [&] {  // pairs touching now (no skin), brute force
    std::vector<std::pair<std::uint32_t, std::uint32_t>> out;
    for (std::uint32_t i = 0; i < store.size(); ++i)
      for (std::uint32_t j = i + 1; j < store.size(); ++j)
        if (distance(store, i, j) < cutoff(store, i, j, 0.0)) out.emplace_back(i, j);
    return out;
  };
  const auto contacts_before = contacts();

  // Each particle moves in a random direction by up to 0.49 skin.
  std::normal_distribution<double> gauss;
  std::uniform_real_distribution<double> length(0, 0.49 * skin);
  for (std::size_t i = 0; i < store.size(); ++i) {
    V3<double> dir;  // one draw per statement: argument order is unspecified
    for (int a = 0; a < 3; ++a) dir[a] = gauss(rng);
    const V3<double> step = dir.normalized() * length(rng);
    store.position[i] += step.cast<T>();
  }
  CHECK_FALSE(list.update(store));
  CHECK(list.rebuild_count() == 1);
  const auto contacts_after = contacts();
  std::size_t new_contacts = 0;
  for (const auto& [i, j] : contacts_after) {
    if (!std::binary_search(contacts_before.begin(), contacts_before.end(), std::pair(i, j)))
      ++new_contacts;
    CHECK(listed(list, i, j));
  }
  CHECK(new_contacts > 0);  // the moves made contacts that did not exist at the build

  // Displacement counts from the last build: 0.3 skin twice is more than skin/2.
  list.invalidate();
  REQUIRE(list.update(store));
  const T step = T(0.3 * skin);
  store.position.x()[17] += step;
  CHECK_FALSE(list.update(store));
  store.position.x()[17] += step;
  CHECK(list.update(store));
  CHECK(list.rebuild_count() == 3);
  check_against_brute_force(list, store);
  CHECK_FALSE(list.update(store));
}

TEST_CASE("adding, removing or replacing particles and invalidate() trigger a rebuild or repair") {
  std::mt19937_64 rng(9);
  ParticleStore<double> store;
  add_cloud(store, rng, 1000, -0.01, 0.02, 0.4e-3, 1e-3);
  HashedCellList<double> list(1.5e-4);
  list.update(store);

  add_cloud(store, rng, 200, -0.01, 0.02, 0.4e-3, 1e-3);
  CHECK(list.update(store));
  check_against_brute_force(list, store);

  for (int r = 0; r < 300; ++r) store.remove_at(rng() % store.size());
  CHECK(list.update(store));
  check_against_brute_force(list, store);

  // Same count, different particle: the id comparison notices.
  const std::size_t n = store.size();
  store.remove_at(3);
  add_cloud(store, rng, 1, -0.01, 0.02, 0.4e-3, 1e-3);
  REQUIRE(store.size() == n);
  CHECK(list.update(store));
  check_against_brute_force(list, store);

  CHECK_FALSE(list.update(store));
  list.invalidate();
  CHECK(list.needs_rebuild(store));
  CHECK(list.update(store));
  CHECK_FALSE(list.update(store));
  // The first build, 200 added (over the repair limit) and invalidate() rebuild; the removals
  // and the replacement are repairs (nothing moved).
  CHECK(list.rebuild_count() == 3);
  CHECK(list.repair_count() == 2);

  while (!store.empty()) store.remove_at(0);
  CHECK(list.update(store));
  CHECK(list.pairs().empty());
  CHECK(list.row_offsets().size() == 1);
}

namespace {

/// The pairs of the list whose particles touch now (distance below r_i + r_j, in T as the
/// scene's force loop tests them), in list order.
template <class T>
std::vector<std::pair<std::uint32_t, std::uint32_t>> touching(const HashedCellList<T>& list,
                                                              const ParticleStore<T>& s) {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> out;
  const auto pairs = list.pairs();
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const std::uint32_t i = pairs.first(k), j = pairs.second(k);
    const V3<T> d = s.position[i] - s.position[j];
    const T reach = s.radius(i) + s.radius(j);
    if (d.squaredNorm() < reach * reach) out.emplace_back(i, j);
  }
  return out;
}

}  // namespace

TEST_CASE_TEMPLATE("a stream-like particle set: repairs keep every contact, in a rebuild's order",
                   T, double, float) {
  // A drifting cloud that gains and loses a few particles per step, as a nozzle's stream does;
  // each step moves every particle by up to a tenth of the skin (a rebuild every few steps).
  std::mt19937_64 rng(23);
  const double skin = 2e-4;
  ParticleStore<T> store;
  add_cloud(store, rng, 400, -0.004, 0.008, 0.3e-3, 0.6e-3);
  HashedCellList<T> list{T(skin)};
  list.update(store);
  const double most_step = 0.1 * skin / std::sqrt(3.0);  // per component
  std::uniform_real_distribution<double> step(-most_step, most_step);
  std::size_t changed_sets = 0;
  for (int s = 0; s < 300; ++s) {
    for (std::size_t i = 0; i < store.size(); ++i)
      for (int a = 0; a < 3; ++a) store.position.component(a)[i] += T(step(rng));
    const std::size_t removals = rng() % 3, additions = rng() % 3;
    for (std::size_t r = 0; r < removals; ++r) store.remove_at(rng() % store.size());
    add_cloud(store, rng, additions, -0.004, 0.008, 0.3e-3, 0.6e-3);
    changed_sets += removals + additions > 0;
    const auto old_keys = list.pair_keys();
    const std::size_t repairs = list.repair_count();
    list.update(store);

    // Sorted i-major, each pair once; no pair beyond the cutoff plus the skin/2 each particle
    // may have moved since its reference; every touching pair listed.
    check_i_major_within(list, store, 2 * skin);
    HashedCellList<T> fresh{T(skin)};
    fresh.update(store);
    const auto touching_now = touching(fresh, store);
    CHECK(touching(list, store) == touching_now);
    std::size_t touching_brute = 0;
    for (std::uint32_t i = 0; i < store.size(); ++i)
      for (std::uint32_t j = i + 1; j < store.size(); ++j) {
        const V3<T> d = store.position[i] - store.position[j];
        const T reach = store.radius(i) + store.radius(j);
        touching_brute += d.squaredNorm() < reach * reach;
      }
    CHECK(touching_now.size() == touching_brute);

    // A repaired list still maps its pairs to the previous list by id.
    if (list.repair_count() > repairs) check_previous_index(list, store, old_keys);
  }
  // Most set changes were repaired; motion still forced rebuilds.
  CHECK(list.repair_count() > changed_sets / 2);
  CHECK(list.rebuild_count() > 10);
  CHECK(list.rebuild_count() + list.repair_count() <= 301);
}

TEST_CASE("a repair falls back to a build: many new particles, a moved one, repairs off, NaN") {
  std::mt19937_64 rng(29);
  const double skin = 2e-4;
  ParticleStore<double> store;
  add_cloud(store, rng, 300, -0.004, 0.008, 0.3e-3, 0.6e-3);
  HashedCellList<double> list(skin);
  list.update(store);
  REQUIRE(list.rebuild_count() == 1);

  add_cloud(store, rng, HashedCellList<double>::repair_addition_limit + 1, -0.004, 0.008, 0.3e-3,
            0.6e-3);
  CHECK(list.update(store));
  CHECK(list.rebuild_count() == 2);
  CHECK(list.repair_count() == 0);

  add_cloud(store, rng, HashedCellList<double>::repair_addition_limit, -0.004, 0.008, 0.3e-3,
            0.6e-3);
  CHECK(list.update(store));
  CHECK(list.repair_count() == 1);
  check_against_brute_force(list, store);  // nothing moved: exactly the cutoff's pairs

  // One particle beyond skin/2 of its reference: the removal elsewhere cannot be repaired.
  store.position.x()[5] += 0.6 * skin;
  store.remove_at(17);
  CHECK(list.update(store));
  CHECK(list.rebuild_count() == 3);
  CHECK(list.repair_count() == 1);

  list.set_repairs_enabled(false);
  CHECK_FALSE(list.repairs_enabled());
  store.remove_at(0);
  CHECK(list.update(store));
  CHECK(list.rebuild_count() == 4);
  list.set_repairs_enabled(true);

  // A new particle at a non-finite position: the build reports it.
  peendem::ParticleInit<double> p = sphere<double>(V3<double>(0, 0, 0), 0.4e-3);
  store.add(p);
  store.position.x()[store.size() - 1] = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(list.update(store), peendem::simulation_error);
}

TEST_CASE_TEMPLATE("a few particles (every pair tested, no cells): the cell search's list", T,
                   double, float) {
  constexpr std::size_t limit = HashedCellList<T>::brute_force_limit;
  std::size_t listed = 0, unlisted = 0;  // over all sizes: pairs on both sides of the cutoff
  for (std::size_t n = 0; n <= limit + 2; ++n) {
    CAPTURE(n);
    std::mt19937_64 rng(100 + n);
    ParticleStore<T> store;
    add_cloud(store, rng, n, -1e-3, 2e-3, 0.3e-3, 0.6e-3);  // crowded: many pairs listed
    HashedCellList<T> list{T(2e-4)}, cells{T(2e-4)};
    peendem::detail::HashedCellListTestAccess::forbid_all_pairs(cells);
    peendem::detail::HashedCellListTestAccess::forbid_sweep(cells);
    CHECK(list.update(store));
    CHECK(cells.update(store));
    check_against_brute_force(list, store);
    // Which path ran: every pair, or else (13 particles, 2 slabs) the sweep.
    CHECK((list.last_build().occupied_cells == 0 && !list.last_build().swept) == (n <= limit));
    REQUIRE(list.pairs().size() == cells.pairs().size());
    CHECK(std::equal(list.pairs().first_data(), list.pairs().first_data() + list.pairs().size(),
                     cells.pairs().first_data()));
    CHECK(std::equal(list.pairs().second_data(), list.pairs().second_data() + list.pairs().size(),
                     cells.pairs().second_data()));
    listed += list.pairs().size();
    unlisted += n * (n - (n > 0)) / 2 - list.pairs().size();
    // The Verlet criterion still applies: no rebuild without motion, one after skin/2.
    CHECK_FALSE(list.update(store));
    if (n > 0) {
      store.position.x()[0] += T(1.5e-4);
      CHECK(list.update(store));
    }
  }
  CHECK(listed > 20);
  CHECK(unlisted > 20);
}

TEST_CASE("a non-finite position is reported as a simulation error") {
  ParticleStore<double> store;
  store.add(sphere<double>(V3<double>(0, 0, 0), 1e-3));
  store.add(sphere<double>(V3<double>(1e-3, 0, 0), 1e-3));
  HashedCellList<double> list(1e-4);
  list.update(store);
  store.position.y()[1] = std::nan("");
  CHECK(list.needs_rebuild(store));
  CHECK_THROWS_AS(list.update(store), peendem::simulation_error);
}

TEST_CASE("radix sort equals std::stable_sort, with and without payload") {
  std::mt19937_64 rng(31);
  std::vector<std::size_t> histogram;
  for (int bits : {1, 7, 11, 12, 23, 40, 64})
    for (std::size_t n : {0, 1, 2, 1000}) {
      CAPTURE(bits);
      CAPTURE(n);
      const std::uint64_t mask = bits == 64 ? ~std::uint64_t(0) : (std::uint64_t(1) << bits) - 1;
      std::vector<std::uint64_t> keys(n), spare;
      std::vector<std::uint32_t> payload(n), spare_payload;
      for (std::size_t i = 0; i < n; ++i) {
        keys[i] = rng() & mask & (i % 3 ? ~std::uint64_t(0) : 0xff);  // many repeated keys
        payload[i] = static_cast<std::uint32_t>(i);
      }
      std::vector<std::pair<std::uint64_t, std::uint32_t>> expected;
      for (std::size_t i = 0; i < n; ++i) expected.emplace_back(keys[i], payload[i]);
      std::stable_sort(expected.begin(), expected.end(),
                       [](const auto& a, const auto& b) { return a.first < b.first; });
      auto keys_only = keys;
      peendem::detail::radix_sort(keys, spare, &payload, &spare_payload, n, bits, histogram);
      peendem::detail::radix_sort(keys_only, spare, nullptr, nullptr, n, bits, histogram);
      for (std::size_t i = 0; i < n; ++i) {
        CHECK(keys[i] == expected[i].first);
        CHECK(payload[i] == expected[i].second);
        CHECK(keys_only[i] == expected[i].first);
      }
    }
}

TEST_CASE("match_pairs finds equal keys and marks new ones") {
  const std::vector<PairKey> previous = {{1, 5}, {0, 2}, {3, 4}, {2, 9}};
  const std::vector<PairKey> current = {{3, 4}, {7, 8}, {0, 2}, {2, 9}, {1, 6}};
  const auto index = peendem::match_pairs(previous, current);
  CHECK(index == std::vector<std::uint32_t>{2, peendem::no_previous_pair, 1, 3,
                                            peendem::no_previous_pair});
  CHECK(peendem::make_pair_key(9, 4) == PairKey{4, 9});
  CHECK(peendem::PairKeyHash{}(PairKey{4, 9}) != peendem::PairKeyHash{}(PairKey{9, 4}));
}

TEST_CASE("previous_pair_index carries history across rebuilds, by index and by id") {
  std::mt19937_64 rng(13);
  const double skin = 1e-4;
  ParticleStore<double> store;
  add_cloud(store, rng, 1200, -0.01, 0.02, 0.4e-3, 1e-3);
  HashedCellList<double> list(skin);
  list.update(store);
  for (auto k : list.previous_pair_index()) CHECK(k == peendem::no_previous_pair);

  auto check_history = [&](const std::vector<PairKey>& old_keys) {
    const auto [carried, fresh] = check_previous_index(list, store, old_keys);
    CHECK(carried > 0);
    CHECK(fresh > 0);
  };

  // Movement-only rebuild (same ids: merge path).
  auto old_keys = list.pair_keys();
  std::uniform_real_distribution<double> shift(-0.6 * skin, 0.6 * skin);
  for (std::size_t i = 0; i < store.size(); ++i)
    for (int a = 0; a < 3; ++a) store.position.component(a)[i] += shift(rng);
  REQUIRE(list.update(store));
  check_history(old_keys);

  // Removals renumber indices; additions bring new pairs (key path).
  old_keys = list.pair_keys();
  for (int r = 0; r < 100; ++r) store.remove_at(rng() % store.size());
  add_cloud(store, rng, 100, -0.01, 0.02, 0.4e-3, 1e-3);
  REQUIRE(list.update(store));
  check_history(old_keys);

  // invalidate() keeps the previous list too.
  old_keys = list.pair_keys();
  list.invalidate();
  REQUIRE(list.update(store));
  const auto same = list.previous_pair_index();
  for (std::size_t k = 0; k < same.size(); ++k) CHECK(same[k] == k);
  CHECK(list.pair_keys() == old_keys);
}

TEST_CASE("the list is a function of the particles, not of insertion order or history") {
  std::mt19937_64 rng(17);
  ParticleStore<double> forward;
  add_cloud(forward, rng, 2000, -0.02, 0.04, 0.3e-3, 1.2e-3);
  ParticleStore<double> reversed;  // the same particles inserted last-to-first
  for (std::size_t i = forward.size(); i-- > 0;)
    reversed.add(sphere<double>(V3<double>(forward.position[i]), forward.radius(i)));

  HashedCellList<double> a(2e-4), b(2e-4), c(2e-4);
  a.update(forward);
  b.update(forward);
  c.update(reversed);
  const auto pa = a.pairs(), pb = b.pairs();
  REQUIRE(pa.size() == pb.size());
  CHECK(std::equal(pa.first_data(), pa.first_data() + pa.size(), pb.first_data()));
  CHECK(std::equal(pa.second_data(), pa.second_data() + pa.size(), pb.second_data()));

  // Rebuilding on unchanged input reproduces the list exactly.
  const std::vector<std::uint32_t> first(pa.first_data(), pa.first_data() + pa.size());
  const std::vector<std::uint32_t> second(pa.second_data(), pa.second_data() + pa.size());
  a.invalidate();
  a.update(forward);
  CHECK(std::equal(first.begin(), first.end(), a.pairs().first_data()));
  CHECK(std::equal(second.begin(), second.end(), a.pairs().second_data()));

  // Reversed insertion: the same set of pairs once indices are mapped back.
  const std::size_t n = forward.size();
  std::vector<std::pair<std::uint32_t, std::uint32_t>> mapped;
  for (std::size_t k = 0; k < c.pairs().size(); ++k) {
    const auto i = static_cast<std::uint32_t>(n - 1 - c.pairs().first(k));
    const auto j = static_cast<std::uint32_t>(n - 1 - c.pairs().second(k));
    mapped.emplace_back(std::min(i, j), std::max(i, j));
  }
  std::sort(mapped.begin(), mapped.end());
  REQUIRE(mapped.size() == first.size());
  for (std::size_t k = 0; k < mapped.size(); ++k)
    CHECK(mapped[k] == std::pair(first[k], second[k]));
}

TEST_CASE("NoPairs is empty, stores nothing and satisfies PairSource") {
  static_assert(std::is_empty_v<NoPairs>);
  static_assert(!NoPairs::needs_pairs);
  static_assert(HashedCellList<double>::needs_pairs);
  static_assert(peendem::PairSource<NoPairs, ParticleStore<double>>);
  static_assert(peendem::PairSource<NoPairs, ParticleStore<float>>);
  static_assert(peendem::PairSource<HashedCellList<double>, ParticleStore<double>>);
  static_assert(peendem::PairSource<HashedCellList<float>, ParticleStore<float>>);
  static_assert(!peendem::PairSource<HashedCellList<float>, ParticleStore<double>>);
  static_assert(!peendem::PairSource<int, ParticleStore<double>>);
  struct Holder {  // an empty policy member costs nothing
    [[no_unique_address]] NoPairs pairs;
    double payload;
  };
  static_assert(sizeof(Holder) == sizeof(double));

  ParticleStore<double> store;
  store.add(sphere<double>(V3<double>(0, 0, 0), 1e-3));
  store.add(sphere<double>(V3<double>(1e-3, 0, 0), 1e-3));  // overlapping, yet no pairs
  NoPairs none;
  CHECK_FALSE(none.update(store));
  none.invalidate();
  CHECK(none.pairs().size() == 0);
  CHECK(none.pairs().empty());
  CHECK(none.rebuild_count() == 0);
  CHECK(none.previous_pair_index().empty());
}

TEST_CASE("large build: shuffled jittered cubic lattice, 6 neighbours each, exact pair count") {
  // 58^3 = 195112 particles on a simple cubic lattice of spacing a, each axis jittered by up to
  // 0.02 a, radii in [0.45, 0.5] a, skin 0.2 a. Nearest neighbours are at most
  // (1 + 0.04 sqrt 3) a = 1.07 a apart, below the smallest cutoff 1.1 a; second neighbours at
  // least (sqrt 2 - 0.07) a = 1.34 a, above the largest cutoff 1.2 a. So the pairs are exactly
  // the lattice bonds: 3 m^2 (m - 1) for an m^3 block.
  constexpr int m = 58;
  const double a = 0.6e-3;
  std::mt19937_64 rng(19);
  std::vector<int> sites(m * m * m);
  std::iota(sites.begin(), sites.end(), 0);
  std::shuffle(sites.begin(), sites.end(), rng);  // spatially incoherent storage order
  std::uniform_real_distribution<double> jitter(-0.02 * a, 0.02 * a), rad(0.45 * a, 0.5 * a);
  ParticleStore<double> store;
  store.reserve(sites.size());
  const double origin = -0.017;  // straddles zero: negative and positive cells
  for (int site : sites) {
    const int ix = site % m, iy = (site / m) % m, iz = site / (m * m);
    V3<double> centre(origin + ix * a, origin + iy * a, origin + iz * a);
    for (int axis = 0; axis < 3; ++axis) centre[axis] += jitter(rng);
    store.add(sphere<double>(centre, rad(rng)));
  }
  HashedCellList<double> list(0.2 * a);
  REQUIRE(list.update(store));
  CHECK(list.last_build().dense_grid);
  const auto pairs = list.pairs();
  CHECK(pairs.size() == std::size_t(3) * m * m * (m - 1));
  std::size_t non_bonds = 0;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const int s = sites[pairs.first(k)], t = sites[pairs.second(k)];
    const int d = std::abs(s % m - t % m) + std::abs((s / m) % m - (t / m) % m) +
                  std::abs(s / (m * m) - t / (m * m));
    non_bonds += d != 1;
  }
  CHECK(non_bonds == 0);
}

TEST_CASE("large build: 2e5 uniform random centres, ~6 candidates each, vs closed form") {
  // For two points uniform in a cube of side L, P(|x1 - x2| < c) with u = c / L <= 1 is
  // 4 pi u^3 / 3 - 3 pi u^4 / 2 + 8 u^5 / 5 - u^6 / 6 (integral of the ball against the
  // triangular density prod (1 - |u_k|) of coordinate differences). Expected pair count
  // N (N - 1) / 2 * P; its standard deviation here is ~0.15 %.
  const std::size_t n = 200000;
  const double radius = 0.29e-3, skin = 0.05e-3, c = 2 * radius + skin;
  const double density = 6 / (4.0 / 3.0 * std::numbers::pi * c * c * c);
  const double side = std::cbrt(double(n) / density);
  const double u = c / side, pi = std::numbers::pi;
  const double p = 4 * pi * std::pow(u, 3) / 3 - 1.5 * pi * std::pow(u, 4) +
                   1.6 * std::pow(u, 5) - std::pow(u, 6) / 6;
  const double expected = 0.5 * double(n) * double(n - 1) * p;

  std::mt19937_64 rng(23);
  ParticleStore<double> store;
  store.reserve(n);
  add_cloud(store, rng, n, -0.5 * side, side, radius, radius);
  HashedCellList<double> list(skin);
  REQUIRE(list.update(store));
  CHECK(double(list.pairs().size()) == doctest::Approx(expected).epsilon(0.01).scale(0));
  CHECK(double(list.pairs().size()) / double(n) == doctest::Approx(2.9).epsilon(0.05).scale(0));
}
