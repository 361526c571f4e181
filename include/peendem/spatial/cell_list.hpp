// peendem/spatial/cell_list.hpp: Verlet list of candidate particle pairs from a hashed uniform
// grid over an unbounded domain. SI units (lengths in m).
//
// A pair (i, j), i < j, is a candidate when |x_i - x_j| < r_i + r_j + skin. Rebuild:
//  1. cell size h = max(requested, 2 r_max + skin) plus a rounding margin, so every candidate
//     pair lies in the same or in adjacent cells;
//  2. each particle's cell floor(x / h), relative to the lowest occupied cell, is packed into one
//     64-bit key (x in the low bits). The key is an exact, order-preserving hash: the domain
//     needs no bounds, only occupied cells exist. If a spread cloud needs more than 64 bits, the
//     occupied cells of the widest axes are renumbered densely (gaps shrink to one empty cell);
//  3. a stable radix sort by key puts the particles in cell order, and their positions and radii
//     are gathered in that order, so the search reads contiguous memory;
//  4. each cell is searched against itself and its 13 "forward" neighbours (one of each pair of
//     opposite offsets): 1 + 4 runs of consecutive keys, each followed by a cursor that only
//     moves forward (no random look-ups), and each candidate pair is met exactly once;
//  5. pairs, packed as one integer (first, second), are radix-sorted: the list is i-major and a
//     build's list depends on the input only, not on the storage order of cells (deterministic).
// Sweep: a cloud that is thin along one axis for its count (a stream of shots, a few
// particles spread wide) skips the cells too. The particles are sorted by their slab along
// the axis of their largest variance (the cell index along it), and each is tested against
// the later particles of its own slab and of the next one, which holds every candidate once.
// It is taken when these windows hold at most sweep_window_limit particles per particle on
// average (checked before the search); a dense bed keeps the cell search.
// Up to brute_force_limit (12) particles, a build skips the cells and tests every pair i < j
// with the same criterion, giving the same i-major list (a multi-rate scene's few active shots
// rebuild often).
//
// Verlet criterion (`update`): while no particle has moved more than skin/2 from where it was at
// the last build (its reference position), two particles now closer than r_i + r_j were closer
// than r_i + r_j + skin then, so every contact is still in the list. ParticleStore never reuses
// an id, so an id array equal to the one at the last build means the same particles at the same
// indices. Radii are fixed per id, so they need no check. A store's changes() stamp equal to
// the one at the last build or repair says the same without reading the ids.
//
// Travel bound: `update(store, travel)` takes the caller's bound on how far (m) any particle
// moved since the previous update. The list keeps the sum of these bounds since it last
// measured the displacements (the measured largest one, or 0 after a build), and skips the
// measurement while that sum stays below skin/2 (a relative 64 eps under it, so that a skipped
// test is one the measurement would have passed too): the list, its rebuilds and repairs are
// exactly those of `update(store)`. A scene with no particle faster than about
// skin / (2 dt) then measures once per rebuild instead of once per step.
//
// Moving frame: `update(store, travel, elapsed)` says also that `elapsed` seconds passed since
// the previous update. The list then measures the displacements in a frame moving at
// frame_velocity(), the midpoint of the particles' velocity box at the last build (a jet, a
// chute flow: the particles move together; at rest instead when the fastest particle would be
// faster relative to the midpoint than at rest), and `travel` bounds the moves in that frame. Any
// common offset U keeps the Verlet argument, |x_i - x_j| >= |ref_i - ref_j| - |x_i - ref_i - U|
// - |x_j - ref_j - U|, so the criterion is |x_i - ref_i - U| <= skin/2 with U = frame_velocity
// times the time since the build (summed; its roundings, 4 eps of |U| per update, go into the
// travel). A stream of shots going in and coming back at 100 and 40 m/s moves at most 70 m/s
// in the frame of -30 m/s. The other updates leave U as it is.
//
// Possible contacts: after any update, every particle is within largest_move() of its
// reference (in the frame), so a pair can touch only if its spheres' gap at the references
// is below twice that. The list keeps each pair's reference gap (lowered by a relative 8 eps
// for the roundings of both tests), and for_each_possible_contact visits only the pairs
// below: right after a build only the ones touching then, more as the moves grow, and the
// whole list once a move could reach skin/2.
//
// Revisits: for_each_possible_contact(store, visit), whose visit says whether the pair touches,
// also remembers each pair it finds apart: its gap now (lowered for roundings) could close only
// once the travel bounds given to `update` since add up to half of it, for each particle moves
// at most their sum (in the frame, and a common shift does not change a pair's gap). The list
// keeps that sum (the travel clock) and skips the pair until then. Shots side by side in a jet
// stay apart for many steps: 10 visits a step in the 10,000-shot scene became 1.4. The clock
// starts again at each build or repair, after an update without a bound, and every 1024
// updates (so that its own rounding, which the thresholds allow for, stays below 2048 eps).
// After an update without a bound the call visits as for_each_possible_contact(visit) does.
//
// Repair: when only the particle set changed (a stream's shot emitted or removed), `update`
// repairs the list instead of rebuilding it, provided every remaining particle is still within
// skin/2 of its reference and at most repair_addition_limit particles are new. Kept pairs are
// renumbered by id; a new particle takes its current position as its reference and is tested
// against every other particle's reference with the build's criterion, which is the criterion
// the Verlet argument needs. The repaired list is sorted i-major like a built one, so the pairs
// in contact appear in the same order as after a rebuild (a force loop over them sums in the
// same order); only the candidates not in contact may differ.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cfloat>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numeric>
#include <span>
#include <string>
#include <utility>
#include <vector>
#include <xsimd/xsimd.hpp>

#include "peendem/core/detail/batch_scan.hpp"
#include "peendem/core/error.hpp"
#include "peendem/core/lanes.hpp"
#include "peendem/core/particles.hpp"
#include "peendem/spatial/detail/radix_sort.hpp"
#include "peendem/spatial/pairs.hpp"

namespace peendem {

namespace detail {
struct HashedCellListTestAccess;
}

template <class T = double>
class HashedCellList {
public:
  using scalar_type = T;
  using id_type = std::uint64_t;
  static constexpr bool needs_pairs = true;

  /// What the last build saw and did.
  struct BuildStats {
    std::size_t particle_count = 0;
    std::size_t pair_count = 0;
    std::size_t occupied_cells = 0;
    std::size_t compressed_axes = 0;  ///< axes whose occupied cells were renumbered densely
    int merged_bits = 0;              ///< cells merged by 2^merged_bits (0 unless > ~1e6, spread)
    int key_bits = 0;                 ///< bits of the cell key in use
    bool dense_grid = false;          ///< keys index the bounding box of cells (else sparse)
    double cell_size = 0;             ///< m, as used
    bool swept = false;               ///< built by the sweep along one axis (see the header)
  };

  /// skin: extra search distance (m), finite, >= 0. The cell size follows the particles.
  explicit HashedCellList(T skin) : skin_(skin) { require_non_negative("skin", skin); }

  /// cell_size (m), finite, > 0, is a lower bound: a build raises it to 2 r_max + skin when the
  /// particles need more (particles may be added later, so a small value is not an error).
  HashedCellList(T skin, T cell_size) : HashedCellList(skin) {
    require_positive("cell_size", cell_size);
    requested_cell_size_ = cell_size;
  }

  /// Rebuilds if `needs_rebuild(store)`, or repairs the list when only the particle set changed
  /// (see the header); returns whether the list changed.
  bool update(const ParticleStore<T>& store) {
    travel_ = std::numeric_limits<T>::infinity();  // unknown: measure
    revisits_valid_ = false;                        // ... and forget the pairs' revisits
    bounded_ = false;
    return update_measuring(store);
  }

  /// As update(store), given `travel` (m): a bound on how far any particle moved since the
  /// previous update (see the header). A NaN or infinite bound measures, as update(store).
  bool update(const ParticleStore<T>& store, T travel) {
    travel_ += travel;
    bounded_ = travel <= std::numeric_limits<T>::max();
    advance_clock(travel);
    if (built_ && !invalidated_ && travel_ <= trusted_travel() && same_particles_noted(store))
      return false;
    return update_measuring(store);
  }

  /// As update(store, travel), `elapsed` (s) after the previous update, with the moves measured
  /// and `travel` bounding them in the frame moving at frame_velocity() (see the header). The
  /// first such call has the next build choose a frame (until then it is at rest).
  bool update(const ParticleStore<T>& store, T travel, T elapsed) {
    moving_frame_ = true;
    T shifted = T(0);
    for (int a = 0; a < 3; ++a) {
      frame_shift_[a] += frame_velocity_[a] * elapsed;
      shifted += std::abs(frame_shift_[a]) + std::abs(frame_velocity_[a] * elapsed);
    }
    return update(store, travel + T(4) * std::numeric_limits<T>::epsilon() * shifted);
  }

  /// The velocity (m/s) of the frame the moves are measured in: zero unless a caller gives
  /// elapsed times (update(store, travel, elapsed)); then chosen at each build.
  [[nodiscard]] const std::array<T, 3>& frame_velocity() const noexcept {
    return frame_velocity_;
  }

  /// True before the first build, after `invalidate()`, when the particle ids differ from the
  /// last build (count, order or identity), or when a particle moved more than skin/2 since.
  [[nodiscard]] bool needs_rebuild(const ParticleStore<T>& store) const noexcept {
    if (!built_ || invalidated_ || !same_particles(store)) return true;
    return !(largest_move_squared(store) <= half_skin_squared());
  }

  /// Forces a rebuild at the next `update` (the previous list is still kept for history).
  void invalidate() noexcept { invalidated_ = true; }

  /// Rebuilds now. Throws simulation_error if a position is not finite.
  void build(const ParticleStore<T>& store) {
    const std::size_t n = store.size();
    require_in("particle_count", n, std::size_t(0), bound::closed,
               std::size_t(std::numeric_limits<std::uint32_t>::max() - 1), bound::closed);
    const T* position[3] = {store.position.x(), store.position.y(), store.position.z()};
    const T* radius = store.radius();

    double max_radius = 0;
    double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    for (std::size_t i = 0; i < n; ++i) {
      for (int a = 0; a < 3; ++a) {
        const double v = position[a][i];
        if (!std::isfinite(v))
          throw simulation_error(
              "HashedCellList: particle id " + std::to_string(store.id(i)) + " (index " +
              std::to_string(i) + ") has a non-finite position (" +
              detail::format_value(position[0][i]) + ", " + detail::format_value(position[1][i]) +
              ", " + detail::format_value(position[2][i]) + ")");
        lo[a] = i == 0 ? v : std::min(lo[a], v);
        hi[a] = i == 0 ? v : std::max(hi[a], v);
      }
      max_radius = std::max(max_radius, double(radius[i]));
    }
    double max_abs_coordinate = 0;
    for (int a = 0; a < 3; ++a)
      max_abs_coordinate = std::max({max_abs_coordinate, std::abs(lo[a]), std::abs(hi[a])});

    // Keep the previous list for previous_pair_index(); take the new reference state.
    first_.swap(previous_first_);
    second_.swap(previous_second_);
    ids_.swap(previous_ids_);
    had_previous_ = built_;
    ids_.assign(store.id(), store.id() + n);
    ids_stamp_ = store.changes();
    travel_ = T(0);
    ref_x_.assign(position[0], position[0] + n);
    ref_y_.assign(position[1], position[1] + n);
    ref_z_.assign(position[2], position[2] + n);
    if (moving_frame_) choose_frame(store);

    // Margins: the pair test runs in T (relative error ~ a few eps_T), and floor(x / h) in
    // double misplaces a cell boundary by at most ~2 eps_double |x|, on either side.
    const double needed = std::max(double(requested_cell_size_), 2 * max_radius + double(skin_));
    double h = needed * (1 + 64 * double(std::numeric_limits<T>::epsilon())) +
               16 * DBL_EPSILON * max_abs_coordinate;
    if (!(h > 0)) h = 1;  // no particles and no skin: any size will do
    if (allow_all_pairs_ && n <= brute_force_limit) {
      build_by_all_pairs(store, h);
      return;
    }
    const double inverse_h = 1 / h;
    // Monotone in v, so the extreme positions give the extreme cells.
    auto cell_of = [inverse_h](double v) {
      constexpr double limit = 4503599627370496.0;  // 2^52: exact in double, no overflow below
      return static_cast<std::int64_t>(std::clamp(std::floor(v * inverse_h), -limit, limit));
    };
    if (allow_sweep_ && build_by_sweep(store, h, lo, hi, cell_of)) return;

    // Key layout: per axis, the cell relative to the lowest one, +1 so that the neighbours
    // at -1 and +1 are representable without borrowing from the next field.
    std::int64_t cell_min[3];
    std::uint64_t extent[3];  // largest relative cell on the axis
    int shift[3] = {0, 0, 0};
    bool compressed[3] = {false, false, false};
    for (int a = 0; a < 3; ++a) {
      cell_min[a] = cell_of(lo[a]);
      extent[a] = n ? std::uint64_t(cell_of(hi[a]) - cell_min[a]) : 0;
    }
    auto axis_bits = [&](int a) { return int(std::bit_width((extent[a] >> shift[a]) + 2)); };
    auto total_bits = [&] { return axis_bits(0) + axis_bits(1) + axis_bits(2); };
    // Too wide (a spread cloud): renumber the occupied cells of the widest axes densely, gaps
    // shrunk to one empty cell, which keeps who is adjacent to whom.
    while (total_bits() > key_bit_budget_) {
      int widest = -1;
      for (int a = 0; a < 3; ++a)
        if (!compressed[a] && (widest < 0 || axis_bits(a) > axis_bits(widest))) widest = a;
      if (widest < 0) break;
      compress_axis(widest, position[widest], n, cell_of, extent[widest]);
      compressed[widest] = true;
    }
    // Still too wide (over ~1e6 particles, spread on all axes): merge neighbouring cells by
    // halving the widest axis. c -> c >> s is monotone and moves neighbours at most one
    // apart, so the search stays complete; only its speed suffers.
    while (total_bits() > std::max(key_bit_budget_, 6)) {  // 6: two bits per axis at least
      int widest = 0;
      for (int a = 1; a < 3; ++a)
        if (axis_bits(a) > axis_bits(widest)) widest = a;
      ++shift[widest];
    }
    // Two key layouts with the same neighbour arithmetic (x +- 1, y +- row, z +- plane):
    // dense, an index into the bounding box of cells padded by one, when that box has at most
    // ~8 cells per particle; otherwise sparse, the fields packed into bits.
    std::uint64_t span[3];
    double box_cells = 1;
    for (int a = 0; a < 3; ++a) {
      span[a] = (extent[a] >> shift[a]) + 3;
      box_cells *= double(span[a]);
    }
    // (+ 64: a few particles spread wide, as multi-rate stepping's active set often is, would
    // otherwise pay a scan of thousands of empty cells per rebuild.)
    const bool dense = allow_dense_ && box_cells <= 8.0 * double(n) + 64;
    const int x_bits = axis_bits(0), xy_bits = x_bits + axis_bits(1);
    const std::uint64_t row = dense ? span[0] : std::uint64_t(1) << x_bits;
    const std::uint64_t plane = dense ? span[0] * span[1] : std::uint64_t(1) << xy_bits;
    const int key_bits =
        dense ? int(std::bit_width(span[0] * span[1] * span[2] - 1)) : total_bits();

    // Keys, then a stable LSD radix sort of (key, particle) on the bits in use.
    keys_.resize(n);
    order_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      std::uint64_t field[3];
      for (int a = 0; a < 3; ++a) {
        const std::uint64_t relative = compressed[a]
                                           ? compressed_cell_[a][i]
                                           : std::uint64_t(cell_of(position[a][i]) - cell_min[a]);
        field[a] = (relative >> shift[a]) + 1;
      }
      keys_[i] = field[2] * plane + field[1] * row + field[0];
      order_[i] = static_cast<std::uint32_t>(i);
    }
    detail::radix_sort(keys_, spare_keys_, &order_, &spare_order_, n, key_bits, histogram_);

    // Gather in cell order; count the cells (runs of equal keys).
    gather_sorted(store);
    std::size_t cell_count = 0;
    for (std::size_t p = 0; p < n; ++p) cell_count += p == 0 || keys_[p] != keys_[p - 1];

    // Search each particle against the later ones in its cell and those in its 13 forward
    // neighbour cells: the next cell along x, and x-1..x+1 in the rows (y+1, z), (y-1, z+1),
    // (y, z+1), (y+1, z+1). Cells of one row are consecutive keys, so each of these is one
    // contiguous run of sorted particles. A found pair is written as
    // (smaller index) << index_bits | (larger index) without a branch, and kept by advancing
    // the count when it passes the test.
    const int index_bits = std::max(1, int(std::bit_width(n)));
    std::size_t pair_count = 0;
    const T *sx = sorted_x_.data(), *sy = sorted_y_.data(), *sz = sorted_z_.data();
    const T* sr = sorted_radius_.data();
    const std::uint32_t* index = order_.data();
    // Tests particle p against the runs [begin[r], end[r]), r < 5.
    auto search = [&](std::size_t p, const std::size_t* begin, const std::size_t* end) {
      std::size_t most = 0;
      for (int r = 0; r < 5; ++r) most += end[r] > begin[r] ? end[r] - begin[r] : 0;
      if (found_.size() < pair_count + most)
        found_.resize(std::max(2 * found_.size(), pair_count + most + 1024));
      std::uint64_t* out = found_.data();
      std::size_t count = pair_count;  // a local: `out` could alias a size_t in memory
      const T xp = sx[p], yp = sy[p], zp = sz[p], rp = sr[p] + skin_;
      const std::uint64_t ip = index[p];
      for (int r = 0; r < 5; ++r)
        for (std::size_t q = begin[r]; q < end[r]; ++q) {
          out[count] = pack_pair(ip, index[q], index_bits);
          count += within_cutoff<T>(xp, yp, zp, rp, sx, sy, sz, sr, q);
        }
      pair_count = count;
    };
    const std::uint64_t row_offset[4] = {row, plane - row, plane, plane + row};
    if (dense) {
      // start[k]: first sorted particle with key >= k, for every cell k of the box.
      const std::size_t cells = span[0] * span[1] * span[2];
      dense_start_.resize(cells + 1);
      for (std::size_t k = 0, p = 0; k <= cells; ++k) {
        while (p < n && keys_[p] < k) ++p;
        dense_start_[k] = static_cast<std::uint32_t>(p);
      }
      const std::uint32_t* start = dense_start_.data();
      for (std::size_t p = 0; p < n; ++p) {
        const std::uint64_t key = keys_[p];
        // The rest of the own cell and the next cell along x, then the four rows.
        const std::size_t begin[5] = {p + 1, start[key + row_offset[0] - 1],
                                      start[key + row_offset[1] - 1],
                                      start[key + row_offset[2] - 1],
                                      start[key + row_offset[3] - 1]};
        const std::size_t end[5] = {start[key + 2], start[key + row_offset[0] + 2],
                                    start[key + row_offset[1] + 2], start[key + row_offset[2] + 2],
                                    start[key + row_offset[3] + 2]};
        search(p, begin, end);
      }
    } else {
      // Cells as runs of keys; each row's first cell is found by a cursor that only moves
      // forward, since neighbour keys grow with the cell key.
      cell_key_.clear();
      cell_start_.clear();
      for (std::size_t p = 0; p < n; ++p)
        if (p == 0 || keys_[p] != keys_[p - 1]) {
          cell_key_.push_back(keys_[p]);
          cell_start_.push_back(p);
        }
      cell_start_.push_back(n);
      std::size_t row_cursor[4] = {0, 0, 0, 0};
      for (std::size_t c = 0; c < cell_count; ++c) {
        const std::uint64_t key = cell_key_[c];
        const std::size_t near_end =
            cell_start_[c + 1 < cell_count && cell_key_[c + 1] == key + 1 ? c + 2 : c + 1];
        std::size_t run_begin[5], run_end[5];
        run_end[0] = near_end;
        for (int r = 0; r < 4; ++r) {
          const std::uint64_t first_key = key + row_offset[r] - 1, last_key = first_key + 2;
          std::size_t& b = row_cursor[r];
          while (b < cell_count && cell_key_[b] < first_key) ++b;
          std::size_t e = b;
          while (e < cell_count && cell_key_[e] <= last_key) ++e;
          run_begin[r + 1] = cell_start_[b];
          run_end[r + 1] = cell_start_[e];
        }
        for (std::size_t p = cell_start_[c]; p < cell_start_[c + 1]; ++p) {
          run_begin[0] = p + 1;
          search(p, run_begin, run_end);
        }
      }
    }

    take_found_pairs(pair_count, index_bits, n, radius);
    finish_build({n, pair_count, cell_count,
                  std::size_t(compressed[0] + compressed[1] + compressed[2]),
                  shift[0] + shift[1] + shift[2], key_bits, dense, h});
  }

  /// A bound (m) on how far any particle moved from its reference (in the frame), as of the
  /// last update (see the header).
  [[nodiscard]] T largest_move() const noexcept { return travel_; }

  /// Calls visit(k), k ascending, for every pair k of pairs() whose spheres may touch at the
  /// positions of the last update (|x_i - x_j| < r_i + r_j; see the header): a superset of the
  /// touching pairs, usually a small part of the list.
  template <class Visit>
  void for_each_possible_contact(const Visit& visit) const {
    for_each_possible_contact_in(std::size_t(0), first_.size(), visit);
  }
  /// for_each_possible_contact(visit) over the pairs [begin, end) only.
  template <class Visit>
  void for_each_possible_contact_in(std::size_t begin, std::size_t end,
                                    const Visit& visit) const {
    const T limit = T(2) * travel_ * (T(1) + T(8) * std::numeric_limits<T>::epsilon());
    const T* gap = gaps_.data();
    const auto below = [&]<class S>(std::size_t k) {
      return load_lanes<S>(gap, k) < S(limit);
    };
    detail::scan_in_padded_batches<T>(begin, end, below, [&](std::size_t k, bool possible) {
      if (possible) visit(k);
    });
  }

  /// As for_each_possible_contact(visit), with `visit(k)` returning whether pair k's spheres
  /// touch at the positions of `store`, the store of the last update (see "Revisits" in the
  /// header): a pair found apart is not visited again until the moves since could close its
  /// gap. Every touching pair is still visited, k ascending.
  template <class Visit>
  void for_each_possible_contact(const ParticleStore<T>& store, const Visit& visit) {
    begin_possible_contacts();
    for_each_possible_contact_in(store, std::size_t(0), first_.size(), visit);
  }
  /// What for_each_possible_contact(store, visit) does first, once per update.
  void begin_possible_contacts() {
    if (!bounded_ || revisits_valid_) return;
    revisit_.assign(first_.size() + xsimd::batch<T>::size, T(0));  // padded as gaps_ is
    clock_ = T(0);
    clock_updates_ = 0;
    revisits_valid_ = true;
  }
  /// for_each_possible_contact(store, visit) over the pairs [begin, end) only, after
  /// begin_possible_contacts(). A call writes only its own pairs' revisit times, so calls over
  /// disjoint ranges may run at the same time (core/threads.hpp).
  template <class Visit>
  void for_each_possible_contact_in(const ParticleStore<T>& store, std::size_t begin,
                                    std::size_t end, const Visit& visit) {
    // Moved by an unknown amount (a bed under gravity, at every step): no clock to go by.
    if (!bounded_) {
      for_each_possible_contact_in(begin, end, [&](std::size_t k) { visit(k); });
      return;
    }
    const T limit = T(2) * travel_ * (T(1) + T(8) * std::numeric_limits<T>::epsilon());
    const T clock = clock_;
    const T *gap = gaps_.data(), *again = revisit_.data();
    const auto due = [&]<class S>(std::size_t k) {
      return (load_lanes<S>(gap, k) < S(limit)) & (load_lanes<S>(again, k) <= S(clock));
    };
    detail::scan_in_padded_batches<T>(begin, end, due, [&](std::size_t k, bool possible) {
      if (possible && !visit(k)) note_apart(store, k);
    });
  }

  /// The candidate pairs of the last build: valid until the next rebuild.
  [[nodiscard]] PairView pairs() const noexcept {
    return {first_.data(), second_.data(), first_.size()};
  }
  /// Pairs whose first index is i are [row_offsets()[i], row_offsets()[i + 1]).
  [[nodiscard]] std::span<const std::size_t> row_offsets() const noexcept { return row_start_; }

  /// The id pair of pair k (ids as at the last build).
  [[nodiscard]] PairKey pair_key(std::size_t k) const noexcept {
    return make_pair_key(ids_[first_[k]], ids_[second_[k]]);
  }
  [[nodiscard]] std::vector<PairKey> pair_keys() const {
    std::vector<PairKey> keys(first_.size());
    for (std::size_t k = 0; k < keys.size(); ++k) keys[k] = pair_key(k);
    return keys;
  }

  /// For each current pair, its index in the list before the last rebuild (matched by particle
  /// ids), or `no_previous_pair`. Call it right after an `update` that returned true to carry
  /// per-contact history over; a second rebuild replaces the remembered list.
  [[nodiscard]] std::vector<std::uint32_t> previous_pair_index() const {
    const std::size_t pair_count = first_.size();
    if (!had_previous_) return std::vector<std::uint32_t>(pair_count, no_previous_pair);
    if (previous_ids_ == ids_) {
      // Same particles at the same indices: merge two lexicographically sorted lists, O(P).
      std::vector<std::uint32_t> previous_index(pair_count, no_previous_pair);
      const std::size_t previous_count = previous_first_.size();
      std::size_t q = 0;
      for (std::size_t k = 0; k < pair_count; ++k) {
        const std::uint32_t f = first_[k], s = second_[k];
        while (q < previous_count && (previous_first_[q] < f ||
                                      (previous_first_[q] == f && previous_second_[q] < s)))
          ++q;
        if (q < previous_count && previous_first_[q] == f && previous_second_[q] == s)
          previous_index[k] = static_cast<std::uint32_t>(q);
      }
      return previous_index;
    }
    std::vector<PairKey> previous_keys(previous_first_.size());
    for (std::size_t k = 0; k < previous_keys.size(); ++k)
      previous_keys[k] =
          make_pair_key(previous_ids_[previous_first_[k]], previous_ids_[previous_second_[k]]);
    return match_pairs(previous_keys, pair_keys());
  }

  /// Up to this many particles a build tests every pair instead of sorting them into cells
  /// (the same list, in the same order; a multi-rate scene's few active shots rebuild often).
  static constexpr std::size_t brute_force_limit = 12;
  /// The sweep (see the header) is taken while its windows hold at most this many particles
  /// per particle on average.
  static constexpr std::size_t sweep_window_limit = 32;

  /// A repair adds at most this many particles (each is tested against all the others).
  static constexpr std::size_t repair_addition_limit = 16;
  /// Repairs are on by default; off, every change of the particle set rebuilds the list.
  void set_repairs_enabled(bool enabled) noexcept { allow_repair_ = enabled; }
  [[nodiscard]] bool repairs_enabled() const noexcept { return allow_repair_; }

  [[nodiscard]] T skin() const noexcept { return skin_; }
  /// Builds so far (a repair is not a build).
  [[nodiscard]] std::size_t rebuild_count() const noexcept { return rebuild_count_; }
  /// Repairs so far (particle set changed, list kept; see the header).
  [[nodiscard]] std::size_t repair_count() const noexcept { return repair_count_; }
  /// Updates so far that measured the particles' moves (the others: the travel bound, or a
  /// first build, a changed particle set or invalidate() settled them).
  [[nodiscard]] std::size_t measurement_count() const noexcept { return measurement_count_; }
  [[nodiscard]] const BuildStats& last_build() const noexcept { return stats_; }

private:
  [[nodiscard]] T half_skin_squared() const noexcept { return (skin_ / T(2)) * (skin_ / T(2)); }
  /// The largest travel_ that skips the measurement: skin/2, a relative 64 eps under it (the
  /// measurement's own rounding is a few eps).
  [[nodiscard]] T trusted_travel() const noexcept {
    return skin_ / T(2) * (T(1) - T(64) * std::numeric_limits<T>::epsilon());
  }
  /// A bound on the largest move from a measured squared one: its square root, raised by 16
  /// eps for the roundings of both.
  [[nodiscard]] static T travel_from(T largest_squared) noexcept {
    return std::sqrt(largest_squared) * (T(1) + T(16) * std::numeric_limits<T>::epsilon());
  }

  /// The travel clock (see "Revisits" in the header) takes an update's bound; an unknown bound
  /// forgets the revisits, and so does the 1024th update since they were last forgotten.
  void advance_clock(T travel) noexcept {
    if (!revisits_valid_) return;
    if (!(travel <= std::numeric_limits<T>::max()) || ++clock_updates_ > 1024) {
      revisits_valid_ = false;
      return;
    }
    clock_ += travel;
  }
  /// Pair k's spheres are apart at the store's positions: it is due again when the clock has
  /// advanced by half its gap, the gap lowered by a relative 16 eps of distance and reach (the
  /// roundings of this and of the visit's test), the threshold by 2048 eps of the clock (its
  /// sum's rounding over up to 1024 updates). No gap left: due at every call.
  void note_apart(const ParticleStore<T>& store, std::size_t k) noexcept {
    constexpr T eps = std::numeric_limits<T>::epsilon();
    const std::uint32_t i = first_[k], j = second_[k];
    const T *x = store.position.x(), *y = store.position.y(), *z = store.position.z();
    const T dx = x[i] - x[j], dy = y[i] - y[j], dz = z[i] - z[j];
    const T distance = std::sqrt(dx * dx + dy * dy + dz * dz);
    const T reach = store.radius(i) + store.radius(j);
    const T gap = distance - reach - T(16) * eps * (distance + reach);
    revisit_[k] = gap > T(0) ? clock_ + gap / T(2) - T(2048) * eps * clock_ : T(0);
  }

  /// The particles at the indices are the ones of the last build or repair: the store's stamp
  /// as then, or else the same ids. Only reads, so concurrent const queries do not race.
  [[nodiscard]] bool same_particles(const ParticleStore<T>& store) const noexcept {
    if (store.size() != ids_.size()) return false;
    return store.changes() == ids_stamp_ || std::equal(ids_.begin(), ids_.end(), store.id());
  }
  /// same_particles for the update paths, which remember the stamp of a store found the same
  /// (the next call then skips the id comparison).
  [[nodiscard]] bool same_particles_noted(const ParticleStore<T>& store) noexcept {
    if (!same_particles(store)) return false;
    ids_stamp_ = store.changes();
    return true;
  }

  /// The largest squared distance of a particle from its reference (the same particles as at
  /// the last build), NaN if a position is NaN; stops early once one exceeds skin/2.
  [[nodiscard]] T largest_move_squared(const ParticleStore<T>& store) const noexcept {
    const std::size_t n = store.size();
    const T limit = half_skin_squared();
    const T* x = store.position.x();
    const T* y = store.position.y();
    const T* z = store.position.z();
    const T *rx = ref_x_.data(), *ry = ref_y_.data(), *rz = ref_z_.data();
    const T ux = frame_shift_[0], uy = frame_shift_[1], uz = frame_shift_[2];
    T largest = T(0);
    constexpr std::size_t block = 512;  // branch-free inner loop, early exit per block
    for (std::size_t begin = 0; begin < n; begin += block) {
      const std::size_t end = std::min(n, begin + block);
      T block_largest = T(0);
      std::uint32_t moved = 0;  // a count, not a bool: the compiler vectorises the sum
      for (std::size_t i = begin; i < end; ++i) {
        const T dx = x[i] - rx[i] - ux, dy = y[i] - ry[i] - uy, dz = z[i] - rz[i] - uz;
        const T d2 = dx * dx + dy * dy + dz * dz;
        moved += !(d2 <= limit);  // NaN counts: build() reports it
        block_largest = std::max(block_largest, d2);
      }
      if (moved) return std::numeric_limits<T>::quiet_NaN();
      largest = std::max(largest, block_largest);
    }
    return largest;
  }

  /// update(store) once the travel bound has not settled it: measures the displacements and
  /// keeps the list, repairs or rebuilds it.
  bool update_measuring(const ParticleStore<T>& store) {
    if (built_ && !invalidated_ && same_particles_noted(store)) {
      ++measurement_count_;
      const T largest = largest_move_squared(store);
      if (largest <= half_skin_squared()) {
        travel_ = travel_from(largest);
        return false;
      }
    }
    if (!repair(store)) build(store);
    return true;
  }

  /// Sorts the first `pair_count` packed codes of found_ i-major (they sort as integers) and
  /// unpacks them into the list and its row offsets; then the pairs' reference gaps.
  void take_found_pairs(std::size_t pair_count, int index_bits, std::size_t n, const T* radius) {
    detail::radix_sort(found_, spare_found_, nullptr, nullptr, pair_count, 2 * index_bits,
                       histogram_);
    first_.resize(pair_count);
    second_.resize(pair_count);
    row_start_.assign(n + 1, 0);
    const std::uint64_t index_mask = (std::uint64_t(1) << index_bits) - 1;
    for (std::size_t k = 0; k < pair_count; ++k) {
      first_[k] = static_cast<std::uint32_t>(found_[k] >> index_bits);
      second_[k] = static_cast<std::uint32_t>(found_[k] & index_mask);
      ++row_start_[first_[k] + 1];
    }
    std::partial_sum(row_start_.begin(), row_start_.end(), row_start_.begin());
    note_reference_gaps(radius);
  }
  /// gaps_: each pair's gap between its spheres at the references, lowered by a relative 8 eps
  /// of its distance and reach (the roundings of this and of a contact test; see the header);
  /// a batch of room past the last pair, for the padded scans (read, never visited).
  void note_reference_gaps(const T* radius) {
    const std::size_t pair_count = first_.size();
    revisits_valid_ = false;  // a new list: its pairs' revisits are not known
    gaps_.resize(pair_count + xsimd::batch<T>::size);
    std::fill(gaps_.begin() + std::ptrdiff_t(pair_count), gaps_.end(), T(0));
    for (std::size_t k = 0; k < pair_count; ++k) {
      const std::uint32_t i = first_[k], j = second_[k];
      const T dx = ref_x_[i] - ref_x_[j], dy = ref_y_[i] - ref_y_[j], dz = ref_z_[i] - ref_z_[j];
      const T distance = std::sqrt(dx * dx + dy * dy + dz * dz), reach = radius[i] + radius[j];
      gaps_[k] = distance - reach - T(8) * std::numeric_limits<T>::epsilon() * (distance + reach);
    }
  }

  /// The pair test of every search: the particle at (xp, yp, zp), its radius plus the skin
  /// rp_skin, against particles q .. q + lanes of S (xsimd::batch<T>, or T for one) of the
  /// arrays: centres closer than rp_skin plus their radius.
  template <class S>
  static auto within_cutoff(T xp, T yp, T zp, T rp_skin, const T* x, const T* y, const T* z,
                            const T* radius, std::size_t q) noexcept {
    const auto load = [q](const T* a) { return load_lanes<S>(a, q); };
    const S dx = S(xp) - load(x), dy = S(yp) - load(y), dz = S(zp) - load(z);
    const S cutoff = S(rp_skin) + load(radius);
    return dx * dx + dy * dy + dz * dz < cutoff * cutoff;
  }
  /// A pair of particle indices as found_ holds it: (smaller) << index_bits | (larger).
  static std::uint64_t pack_pair(std::uint64_t a, std::uint64_t b, int index_bits) noexcept {
    return a < b ? a << index_bits | b : b << index_bits | a;
  }
  /// The particles' positions and radii in order_, into sorted_*.
  void gather_sorted(const ParticleStore<T>& store) {
    const std::size_t n = store.size();
    // A batch's room past the last particle, for the sweep's padded scans (read, never kept).
    const std::size_t padded = n + xsimd::batch<T>::size;
    for (std::vector<T>* sorted : {&sorted_x_, &sorted_y_, &sorted_z_, &sorted_radius_}) {
      sorted->resize(padded);
      std::fill(sorted->begin() + std::ptrdiff_t(n), sorted->end(), T(0));
    }
    const T *x = store.position.x(), *y = store.position.y(), *z = store.position.z();
    const T* radius = store.radius();
    for (std::size_t p = 0; p < n; ++p) {
      const std::uint32_t i = order_[p];
      sorted_x_[p] = x[i];
      sorted_y_[p] = y[i];
      sorted_z_[p] = z[i];
      sorted_radius_[p] = radius[i];
    }
  }
  /// The moving frame of a build (see the header): the midpoint of the velocity box, unless the
  /// fastest particle relative to it is faster than the fastest at rest (velocities spread
  /// around the origin but not symmetric in the box) or it is not finite: then at rest. Its
  /// shift starts at zero with the new references.
  void choose_frame(const ParticleStore<T>& store) noexcept {
    const std::size_t n = store.size();
    const T* v[3] = {store.velocity.x(), store.velocity.y(), store.velocity.z()};
    std::array<T, 3> middle{};
    for (int a = 0; a < 3; ++a) {
      T lo = n ? v[a][0] : T(0), hi = lo;
      for (std::size_t i = 1; i < n; ++i) lo = std::min(lo, v[a][i]), hi = std::max(hi, v[a][i]);
      middle[a] = lo / T(2) + hi / T(2);
      frame_shift_[a] = T(0);
    }
    T moving = T(0), still = T(0);  // the largest squared speeds in either frame
    for (std::size_t i = 0; i < n; ++i) {
      const T dx = v[0][i] - middle[0], dy = v[1][i] - middle[1], dz = v[2][i] - middle[2];
      moving = std::max(moving, dx * dx + dy * dy + dz * dz);
      still = std::max(still, v[0][i] * v[0][i] + v[1][i] * v[1][i] + v[2][i] * v[2][i]);
    }
    const bool finite = std::isfinite(middle[0] + middle[1] + middle[2]);
    frame_velocity_ = finite && moving < still ? middle : std::array<T, 3>{};
  }
  /// What every build ends with: the list is current, and its figures.
  void finish_build(const BuildStats& stats) noexcept {
    built_ = true;
    invalidated_ = false;
    ++rebuild_count_;
    stats_ = stats;
  }

  /// The repair of the header: false (nothing changed) when the list must be rebuilt instead.
  bool repair(const ParticleStore<T>& store) {
    const std::size_t n = store.size(), m = ids_.size();
    if (!built_ || invalidated_ || !allow_repair_) return false;
    if (allow_all_pairs_ && n <= brute_force_limit) return false;  // a build is as cheap
    if (same_particles_noted(store)) return false;  // the same particles, moved: rebuild
    constexpr std::uint32_t none = std::numeric_limits<std::uint32_t>::max();
    // Old index -> current index (none: removed) and back (none: new), by id; a removal moves
    // one particle, so most particles keep their index and need no look-up.
    const id_type* id = store.id();
    new_index_.assign(m, none);
    old_index_.assign(n, none);
    for (std::size_t o = 0; o < m; ++o) {
      const std::size_t c = o < n && id[o] == ids_[o] ? o : store.index_of(ids_[o]);
      if (c < n) {
        new_index_[o] = static_cast<std::uint32_t>(c);
        old_index_[c] = static_cast<std::uint32_t>(o);
      }
    }
    // References: kept for the particles that stay (each within skin/2 of its own), the current
    // position for the new ones (finite, or the build reports it).
    const T* x = store.position.x();
    const T* y = store.position.y();
    const T* z = store.position.z();
    const T limit = half_skin_squared();
    T largest = T(0);  // squared move of a kept particle
    spare_ref_x_.resize(n);
    spare_ref_y_.resize(n);
    spare_ref_z_.resize(n);
    added_.clear();
    const T ux = frame_shift_[0], uy = frame_shift_[1], uz = frame_shift_[2];
    for (std::size_t c = 0; c < n; ++c) {
      const std::uint32_t o = old_index_[c];
      if (o == none) {
        if (!(std::isfinite(x[c]) && std::isfinite(y[c]) && std::isfinite(z[c]))) return false;
        if (added_.size() == repair_addition_limit) return false;
        added_.push_back(static_cast<std::uint32_t>(c));
        // Its reference as at the build, in the frame: its position less the frame's shift
        // (the move that rounding leaves counts as a kept particle's does).
        const T rx = x[c] - ux, ry = y[c] - uy, rz = z[c] - uz;
        spare_ref_x_[c] = rx, spare_ref_y_[c] = ry, spare_ref_z_[c] = rz;
        const T dx = x[c] - rx - ux, dy = y[c] - ry - uy, dz = z[c] - rz - uz;
        largest = std::max(largest, dx * dx + dy * dy + dz * dz);
        continue;
      }
      const T dx = x[c] - ref_x_[o] - ux, dy = y[c] - ref_y_[o] - uy, dz = z[c] - ref_z_[o] - uz;
      const T d2 = dx * dx + dy * dy + dz * dz;
      if (!(d2 <= limit)) return false;
      largest = std::max(largest, d2);
      spare_ref_x_[c] = ref_x_[o], spare_ref_y_[c] = ref_y_[o], spare_ref_z_[c] = ref_z_[o];
    }

    // Kept pairs renumbered, then each new particle against every other (a pair of new ones
    // once), on the references.
    const int index_bits = std::max(1, int(std::bit_width(n)));
    const std::size_t kept_most = first_.size(), most = kept_most + added_.size() * n;
    if (found_.size() < most) found_.resize(std::max(2 * found_.size(), most + 1024));
    std::uint64_t* out = found_.data();
    std::size_t count = 0;
    for (std::size_t k = 0; k < kept_most; ++k) {
      const std::uint64_t a = new_index_[first_[k]], b = new_index_[second_[k]];
      out[count] = pack_pair(a, b, index_bits);
      count += (a != none) & (b != none);
    }
    const T *rx = spare_ref_x_.data(), *ry = spare_ref_y_.data(), *rz = spare_ref_z_.data();
    const T* radius = store.radius();
    for (const std::uint32_t a : added_) {
      const T xa = rx[a], ya = ry[a], za = rz[a], ra = radius[a] + skin_;
      const auto near = [&]<class S>(std::size_t q) {
        return within_cutoff<S>(xa, ya, za, ra, rx, ry, rz, radius, q);
      };
      // In batches (most hold no candidate): every other particle, except a new one that
      // comes earlier in added_ (met already).
      detail::scan_in_batches<T>(std::size_t(0), n, near, [&](std::size_t q, bool within) {
        out[count] = pack_pair(a, q, index_bits);
        const bool first_meeting = old_index_[q] != none || q > a;
        count += first_meeting & (q != a) & within;
      });
    }

    // Keep the previous list for previous_pair_index(); take the new state.
    first_.swap(previous_first_);
    second_.swap(previous_second_);
    ids_.swap(previous_ids_);
    had_previous_ = true;
    ids_.assign(id, id + n);
    ids_stamp_ = store.changes();
    travel_ = travel_from(largest);
    ref_x_.swap(spare_ref_x_);
    ref_y_.swap(spare_ref_y_);
    ref_z_.swap(spare_ref_z_);
    take_found_pairs(count, index_bits, n, store.radius());
    ++repair_count_;
    return true;
  }

  /// The sweep of the header; false (nothing built) when its windows would be too full.
  template <class CellOf>
  bool build_by_sweep(const ParticleStore<T>& store, double h, const double* lo,
                      const double* hi, const CellOf& cell_of) {
    const std::size_t n = store.size();
    // The axis along which the particles spread most (largest variance, not the widest
    // bounding box, which one stray particle sets).
    int axis = 0;
    double spread[3];
    for (int a = 0; a < 3; ++a) {
      const T* c = store.position.component(a);
      double sum = 0, sum_squares = 0;
      for (std::size_t i = 0; i < n; ++i) {
        const double v = double(c[i]) - lo[a];
        sum += v;
        sum_squares += v * v;
      }
      spread[a] = sum_squares - sum * sum / double(n);
      if (spread[a] > spread[axis]) axis = a;
    }
    const std::int64_t first_slab = cell_of(lo[axis]);
    const std::uint64_t last_slab = std::uint64_t(cell_of(hi[axis]) - first_slab);
    // Spread evenly, the windows would hold ~2 n / slabs: too many already, keep the cells.
    if (2.0 * double(n) > double(sweep_window_limit) * (double(last_slab) + 1)) return false;
    const T* coordinate = store.position.component(axis);
    keys_.resize(n);
    order_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      keys_[i] = std::uint64_t(cell_of(double(coordinate[i])) - first_slab);
      order_[i] = static_cast<std::uint32_t>(i);
    }
    detail::radix_sort(keys_, spare_keys_, &order_, &spare_order_, n,
                       int(std::bit_width(last_slab)), histogram_);
    // The windows: particles after p in its slab and in the next one, up to window_end_[p].
    const std::uint64_t* key = keys_.data();
    window_end_.resize(n);
    std::size_t window_sum = 0;
    for (std::size_t p = 0, e = 0; p < n; ++p) {
      e = std::max(e, p + 1);
      while (e < n && key[e] <= key[p] + 1) ++e;
      window_end_[p] = e;
      window_sum += e - p - 1;
    }
    if (window_sum > sweep_window_limit * n) return false;

    gather_sorted(store);
    const int index_bits = std::max(1, int(std::bit_width(n)));
    if (found_.size() < window_sum) found_.resize(std::max(2 * found_.size(), window_sum + 1024));
    std::uint64_t* out = found_.data();
    std::size_t count = 0;
    const T *sx = sorted_x_.data(), *sy = sorted_y_.data(), *sz = sorted_z_.data();
    const T* sr = sorted_radius_.data();
    const std::uint32_t* index = order_.data();
    for (std::size_t p = 0; p < n; ++p) {
      const std::size_t e = window_end_[p];
      const T xp = sx[p], yp = sy[p], zp = sz[p], rp = sr[p] + skin_;
      const std::uint64_t ip = index[p];
      const auto keep = [&](std::size_t q, bool near) {
        out[count] = pack_pair(ip, index[q], index_bits);
        count += near;
      };
      const auto near = [&]<class S>(std::size_t q) {
        return within_cutoff<S>(xp, yp, zp, rp, sx, sy, sz, sr, q);
      };
      detail::scan_in_padded_batches<T>(p + 1, e, near, keep);  // most hold no candidate
    }
    take_found_pairs(count, index_bits, n, store.radius());
    finish_build({n, count, 0, 0, 0, int(std::bit_width(last_slab)), false, h, true});
    return true;
  }

  void build_by_all_pairs(const ParticleStore<T>& store, double cell_size) {
    const std::size_t n = store.size();
    const T *x = store.position.x(), *y = store.position.y(), *z = store.position.z();
    const T* radius = store.radius();
    first_.clear();
    second_.clear();
    row_start_.assign(n + 1, 0);
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i + 1; j < n; ++j) {
        if (!within_cutoff<T>(x[i], y[i], z[i], radius[i] + skin_, x, y, z, radius, j)) continue;
        first_.push_back(std::uint32_t(i));
        second_.push_back(std::uint32_t(j));
        ++row_start_[i + 1];
      }
    std::partial_sum(row_start_.begin(), row_start_.end(), row_start_.begin());
    note_reference_gaps(radius);
    finish_build({n, first_.size(), 0, 0, 0, 0, false, cell_size});
  }

  // Dense renumbering of the occupied cells along one axis: consecutive cells stay consecutive,
  // any gap becomes one empty cell. O(n log n); only spread clouds need it.
  template <class CellOf>
  void compress_axis(int axis, const T* coordinate, std::size_t n, const CellOf& cell_of,
                     std::uint64_t& extent) {
    std::vector<std::int64_t> cells(n);
    for (std::size_t i = 0; i < n; ++i) cells[i] = cell_of(double(coordinate[i]));
    std::vector<std::int64_t> occupied = cells;
    std::sort(occupied.begin(), occupied.end());
    occupied.erase(std::unique(occupied.begin(), occupied.end()), occupied.end());
    std::vector<std::uint64_t> renumbered(occupied.size(), 0);
    for (std::size_t k = 1; k < occupied.size(); ++k)
      renumbered[k] = renumbered[k - 1] + (occupied[k] - occupied[k - 1] == 1 ? 1 : 2);
    auto& out = compressed_cell_[axis];
    out.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      out[i] = renumbered[std::size_t(
          std::lower_bound(occupied.begin(), occupied.end(), cells[i]) - occupied.begin())];
    extent = renumbered.empty() ? 0 : renumbered.back();
  }

  T skin_;
  T requested_cell_size_ = T(0);
  bool built_ = false;
  bool invalidated_ = false;
  bool had_previous_ = false;
  std::size_t rebuild_count_ = 0;
  std::size_t repair_count_ = 0;
  std::size_t measurement_count_ = 0;
  BuildStats stats_;

  // State at the last build: reference positions and ids (for needs_rebuild) and the list.
  std::vector<T> ref_x_, ref_y_, ref_z_;
  std::vector<id_type> ids_, previous_ids_;
  std::uint64_t ids_stamp_ = std::numeric_limits<std::uint64_t>::max();  // of ids_
  T travel_ = std::numeric_limits<T>::infinity();  // bound on the largest move (update)
  // The moving frame (update with elapsed times): its velocity, and its shift since the build.
  bool moving_frame_ = false;
  std::array<T, 3> frame_velocity_{}, frame_shift_{};
  std::vector<std::uint32_t> first_, second_, previous_first_, previous_second_;
  std::vector<std::size_t> row_start_;
  std::vector<T> gaps_;  // per pair: the gap at the references, lowered (note_reference_gaps)
  // Revisits (see the header): per pair, the travel clock at which it is due again (0: now).
  std::vector<T> revisit_;
  T clock_ = T(0);                 // the sum of the update travels since the revisits were reset
  std::uint32_t clock_updates_ = 0;  // updates summed into clock_
  bool revisits_valid_ = false;
  bool bounded_ = false;  // the last update had a finite travel bound

  int key_bit_budget_ = 64;  // lowered only by tests, to reach the cell-merging path
  bool allow_dense_ = true;  // cleared only by tests, to reach the sparse path
  bool allow_all_pairs_ = true;  // cleared only by tests, to reach the cell search for few
  bool allow_sweep_ = true;      // cleared only by tests, to reach the cell search for sparse
  bool allow_repair_ = true;     // set_repairs_enabled
  friend struct detail::HashedCellListTestAccess;

  // Scratch kept between builds to avoid reallocation.
  std::vector<std::uint64_t> keys_, spare_keys_, cell_key_, found_, spare_found_;
  std::vector<std::uint32_t> order_, spare_order_;
  std::vector<std::size_t> cell_start_, histogram_;
  std::vector<std::uint32_t> dense_start_;
  std::vector<std::uint64_t> compressed_cell_[3];
  std::vector<T> sorted_x_, sorted_y_, sorted_z_, sorted_radius_;
  std::vector<std::size_t> window_end_;  // the sweep's window of each sorted particle
  std::vector<T> spare_ref_x_, spare_ref_y_, spare_ref_z_;
  std::vector<std::uint32_t> new_index_, old_index_, added_;
};

}  // namespace peendem
