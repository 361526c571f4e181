// peendem/core/detail/flat_map.hpp: the scene's store of open contact episodes.
//
// A hash map whose entries live in one dense vector, in the order they were inserted (an erased
// entry's place is taken by the last one), indexed by an open-addressing table of
// {entry index, 32 hash bits} slots with linear probing and backward-shift deletion (no
// tombstones). Compared with std::unordered_map's one heap node per entry, the passes over all
// open contacts each step (the kick's energy shares, ending the untouched episodes) stream
// through contiguous memory, and a lookup costs one probe into an 8-byte-slot table plus one
// entry read. That is what keeps a dense bed's cost per contact-step flat from 1e3 to 1e5
// shots (benchmarks/scaling).
//
// The iteration order is a function of the sequence of inserts and erases only, so it is
// deterministic, and a checkpoint that stores the entries in order and inserts them again in
// that order restores the same order (io/checkpoint.hpp writes maps as key/value pairs).
//
// The subset of std::unordered_map the scene uses: try_emplace, operator[], emplace, find,
// count, erase (by iterator or key), clear, size, empty, begin/end over std::pair<Key, Value>.
// Inserting may move entries (invalidates references and iterators); erasing moves the last
// entry into the erased one's place.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace peendem::detail {

/// splitmix64's finaliser: a 64-bit mix for integer keys.
struct IdHash {
  std::size_t operator()(std::uint64_t z) const noexcept {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return static_cast<std::size_t>(z ^ (z >> 31));
  }
};

template <class Key, class Value, class Hash>
class FlatMap {
public:
  using key_type = Key;
  using mapped_type = Value;
  using value_type = std::pair<Key, Value>;
  using iterator = typename std::vector<value_type>::iterator;
  using const_iterator = typename std::vector<value_type>::const_iterator;

  [[nodiscard]] std::size_t size() const noexcept { return entries_.size(); }
  [[nodiscard]] bool empty() const noexcept { return entries_.empty(); }
  iterator begin() noexcept { return entries_.begin(); }
  iterator end() noexcept { return entries_.end(); }
  const_iterator begin() const noexcept { return entries_.begin(); }
  const_iterator end() const noexcept { return entries_.end(); }

  void clear() noexcept {
    entries_.clear();
    for (Slot& s : slots_) s = Slot{};
  }

  /// The entry of `key`, value-initialised if it was absent; second = inserted.
  std::pair<iterator, bool> try_emplace(const Key& key) {
    if (2 * (entries_.size() + 1) > slots_.size()) grow();
    const std::uint32_t hash = hash32(key);
    for (std::size_t s = hash & mask();; s = (s + 1) & mask()) {
      if (slots_[s].empty()) {
        slots_[s] = {std::uint32_t(entries_.size()), hash};
        entries_.emplace_back(key, Value{});
        return {entries_.end() - 1, true};
      }
      if (slots_[s].hash == hash && entries_[slots_[s].index].first == key)
        return {entries_.begin() + slots_[s].index, false};
    }
  }

  /// try_emplace that first tries the entry at `hint`: a pass that looks keys up in the order
  /// reorder() put the entries in reads them one after another instead of probing the table.
  /// `hint` moves past the entry found; a new entry (appended) leaves it where it was.
  std::pair<iterator, bool> try_emplace_near(const Key& key, std::size_t& hint) {
    if (hint < entries_.size() && entries_[hint].first == key) return {begin() + hint++, false};
    const auto found = try_emplace(key);
    if (!found.second) hint = std::size_t(found.first - begin()) + 1;
    return found;
  }

  /// Puts the entries at indices `first` (distinct, each < size()) in front, in that order,
  /// the others after them in their present order.
  void reorder(const std::vector<std::uint32_t>& first) {
    taken_.assign(entries_.size(), 0);
    scratch_.clear();
    scratch_.reserve(entries_.size());
    for (const std::uint32_t k : first) {
      scratch_.push_back(std::move(entries_[k]));
      taken_[k] = 1;
    }
    for (std::size_t k = 0; k < entries_.size(); ++k)
      if (!taken_[k]) scratch_.push_back(std::move(entries_[k]));
    entries_.swap(scratch_);  // the old storage stays as the next reorder's scratch
    for (Slot& s : slots_) s = Slot{};
    for (std::size_t k = 0; k < entries_.size(); ++k) {
      const std::uint32_t hash = hash32(entries_[k].first);
      std::size_t s = hash & mask();
      while (!slots_[s].empty()) s = (s + 1) & mask();
      slots_[s] = {std::uint32_t(k), hash};
    }
  }

  /// The index of `key`'s entry (begin() + index), or size() if absent.
  [[nodiscard]] std::size_t index_of(const Key& key) const noexcept {
    const std::size_t s = slot_of(key);
    return s == npos ? entries_.size() : slots_[s].index;
  }

  std::pair<iterator, bool> emplace(const Key& key, Value value) {
    auto [it, inserted] = try_emplace(key);
    if (inserted) it->second = std::move(value);
    return {it, inserted};
  }

  Value& operator[](const Key& key) { return try_emplace(key).first->second; }

  iterator find(const Key& key) noexcept {
    const std::size_t s = slot_of(key);
    return s == npos ? end() : entries_.begin() + slots_[s].index;
  }
  const_iterator find(const Key& key) const noexcept {
    const std::size_t s = slot_of(key);
    return s == npos ? end() : entries_.begin() + slots_[s].index;
  }
  [[nodiscard]] std::size_t count(const Key& key) const noexcept { return slot_of(key) != npos; }

  /// Erases the entry at `it`; the last entry moves into its place.
  void erase(iterator it) {
    const std::uint32_t index = std::uint32_t(it - entries_.begin());
    remove_slot(slot_of(it->first));
    const std::uint32_t last = std::uint32_t(entries_.size() - 1);
    if (index != last) {
      slots_[slot_of(entries_[last].first)].index = index;
      entries_[index] = std::move(entries_[last]);
    }
    entries_.pop_back();
  }
  std::size_t erase(const Key& key) {
    const auto it = find(key);
    if (it == end()) return 0;
    erase(it);
    return 1;
  }

private:
  struct Slot {
    std::uint32_t index = ~std::uint32_t(0);
    std::uint32_t hash = 0;
    [[nodiscard]] bool empty() const noexcept { return index == ~std::uint32_t(0); }
  };
  static constexpr std::size_t npos = ~std::size_t(0);

  static std::uint32_t hash32(const Key& key) noexcept {
    const std::uint64_t h = std::uint64_t(Hash{}(key));
    return std::uint32_t(h ^ (h >> 32));
  }
  [[nodiscard]] std::size_t mask() const noexcept { return slots_.size() - 1; }

  [[nodiscard]] std::size_t slot_of(const Key& key) const noexcept {
    if (slots_.empty()) return npos;
    const std::uint32_t hash = hash32(key);
    for (std::size_t s = hash & mask();; s = (s + 1) & mask()) {
      if (slots_[s].empty()) return npos;
      if (slots_[s].hash == hash && entries_[slots_[s].index].first == key) return s;
    }
  }

  /// Empties slot `hole` and shifts the entries after it back, so no probe chain breaks.
  void remove_slot(std::size_t hole) noexcept {
    for (std::size_t s = (hole + 1) & mask();; s = (s + 1) & mask()) {
      if (slots_[s].empty()) break;
      const std::size_t home = slots_[s].hash & mask();
      // Move s into the hole when the hole lies on s's probe path (home .. s, cyclic).
      if (((s - home) & mask()) >= ((s - hole) & mask())) {
        slots_[hole] = slots_[s];
        hole = s;
      }
    }
    slots_[hole] = Slot{};
  }

  void grow() {
    std::vector<Slot> old = std::move(slots_);
    slots_.assign(old.empty() ? 16 : 2 * old.size(), Slot{});
    for (const Slot& o : old) {
      if (o.empty()) continue;
      std::size_t s = o.hash & mask();
      while (!slots_[s].empty()) s = (s + 1) & mask();
      slots_[s] = o;
    }
  }

  std::vector<value_type> entries_;
  std::vector<Slot> slots_;
  std::vector<value_type> scratch_;  ///< reorder's buffer (no allocation per call)
  std::vector<unsigned char> taken_;
};

}  // namespace peendem::detail
