// The contact-episode map (core/detail/flat_map.hpp) against std::map on random operation
// sequences, with a good hash and with one that sends every key to a few home slots (long
// probe chains, so backward-shift deletion is exercised), and its iteration order.
#include <doctest/doctest.h>

#include <cstdint>
#include <map>
#include <random>
#include <vector>

#include "peendem/core/detail/flat_map.hpp"

using peendem::detail::FlatMap;
using peendem::detail::IdHash;

namespace {

struct FourHomes {  // every key hashes to one of four values: worst-case clustering
  std::size_t operator()(std::uint64_t k) const noexcept { return std::size_t(k % 4) * 977; }
};

template <class Hash>
void check_against_std_map(std::uint64_t seed, int operations, std::uint64_t key_range) {
  FlatMap<std::uint64_t, double, Hash> flat;
  std::map<std::uint64_t, double> reference;
  std::mt19937_64 rng(seed);
  for (int step = 0; step < operations; ++step) {
    const std::uint64_t key = rng() % key_range;
    const int op = int(rng() % 4);
    if (op <= 1) {  // insert or update
      const double value = double(rng() % 1000);
      auto [it, inserted] = flat.try_emplace(key);
      REQUIRE(inserted == (reference.count(key) == 0));
      it->second = value;
      reference[key] = value;
    } else if (op == 2) {
      REQUIRE(flat.erase(key) == reference.erase(key));
    } else {
      const auto it = flat.find(key);
      const auto ref = reference.find(key);
      REQUIRE((it == flat.end()) == (ref == reference.end()));
      if (ref != reference.end()) REQUIRE(it->second == ref->second);
    }
    REQUIRE(flat.size() == reference.size());
  }
  // Every entry is found by its key, and the entries are exactly the reference's.
  std::map<std::uint64_t, double> listed;
  for (const auto& [key, value] : flat) {
    CHECK(flat.count(key) == 1);
    listed[key] = value;
  }
  CHECK(listed == reference);
  for (std::uint64_t key = 0; key < key_range; ++key)
    CHECK(flat.count(key) == reference.count(key));
}

}  // namespace

TEST_CASE("random inserts, erases and lookups agree with std::map") {
  check_against_std_map<IdHash>(1, 20000, 300);
  check_against_std_map<IdHash>(2, 20000, 5000);
}

TEST_CASE("keys that share four home slots still insert, erase and find correctly") {
  check_against_std_map<FourHomes>(3, 6000, 200);
}

TEST_CASE("entries iterate in insertion order; an erased one is replaced by the last") {
  FlatMap<std::uint64_t, int, IdHash> m;
  for (std::uint64_t k = 10; k < 15; ++k) m[k] = int(k);
  m.erase(11);  // 14 moves into 11's place
  std::vector<std::uint64_t> order;
  for (const auto& [key, value] : m) order.push_back(key);
  CHECK(order == std::vector<std::uint64_t>{10, 14, 12, 13});
  CHECK(m.find(14)->second == 14);
  m.erase(m.find(13));  // the last entry: nothing moves
  CHECK(m.size() == 3);
  CHECK(m.count(13) == 0);
  m.clear();
  CHECK(m.empty());
  CHECK(m.find(10) == m.end());
  m.emplace(7, 70);
  CHECK(m.emplace(7, 71).second == false);
  CHECK(m[7] == 70);
}

TEST_CASE("the same operations give the same iteration order (determinism)") {
  const auto build = [] {
    FlatMap<std::uint64_t, int, IdHash> m;
    std::mt19937_64 rng(9);
    for (int s = 0; s < 5000; ++s) {
      const std::uint64_t k = rng() % 700;
      if (rng() % 3 == 0) m.erase(k);
      else m[k] = s;
    }
    std::vector<std::pair<std::uint64_t, int>> out(m.begin(), m.end());
    return out;
  };
  CHECK(build() == build());
}

TEST_CASE("reorder puts the listed entries in front; lookups near a hint read them in order") {
  FlatMap<std::uint64_t, int, IdHash> m;
  for (std::uint64_t k = 0; k < 100; ++k) m[k] = int(k);
  for (std::uint64_t k = 0; k < 100; k += 3) m.erase(k);  // scrambles the order
  // The order a pass meets the keys in: descending, every other one.
  std::vector<std::uint32_t> order;
  std::vector<std::uint64_t> keys;
  for (std::uint64_t k = 100; k-- > 0;)
    if (k % 3 != 0 && k % 2 == 0) {
      order.push_back(std::uint32_t(m.index_of(k)));
      keys.push_back(k);
    }
  const std::size_t size = m.size();
  m.reorder(order);
  REQUIRE(m.size() == size);
  for (std::size_t i = 0; i < keys.size(); ++i)
    CHECK(m.begin()[std::ptrdiff_t(i)].first == keys[i]);
  for (std::uint64_t k = 0; k < 100; ++k) {
    CHECK(m.count(k) == (k % 3 != 0));
    if (k % 3 != 0) CHECK(m.find(k)->second == int(k));
  }
  CHECK(m.index_of(3) == m.size());  // absent
  // The same pass again: every lookup is the entry at the hint, and a new key appends.
  std::size_t hint = 0;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const auto [it, inserted] = m.try_emplace_near(keys[i], hint);
    CHECK_FALSE(inserted);
    CHECK(std::size_t(it - m.begin()) == i);
    CHECK(hint == i + 1);
  }
  const std::size_t before = hint;
  const auto [it, inserted] = m.try_emplace_near(1000, hint);
  CHECK(inserted);
  CHECK(std::size_t(it - m.begin()) == m.size() - 1);
  CHECK(hint == before);  // a new entry leaves the hint where it was
}
