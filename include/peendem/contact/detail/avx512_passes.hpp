// peendem/contact/detail/avx512_passes.hpp: the data-movement passes of the pair loop
// (contact/pair_loop.hpp) in AVX-512, for particles with unit-stride arrays. The physics stays in
// the law's single text; these passes only move data, and xsimd 8.1 has neither compress nor a
// 32-bit-index gather for 64-bit lanes, so they are written in intrinsics.
//  - Listing: the contact test of a batch of candidates (8 double, 16 float) with the same fused
//    roundings as the scalar test (pair_contact_measure), so every path lists the same contacts;
//    the contacts' indices, relative positions, radii and history compressed into the chunk's
//    lane buffers at the running count (up to a batch width of lanes past it are written and
//    overwritten by the next batch: the buffers have lane_pad spare lanes); after the law the
//    history goes back by expanding stores, zero where no contact (write_back_history). Double
//    reads x, y, z, r from a packed per-particle copy (one 256-bit load and a transpose per
//    particle, pack_xyzr); float gathers them from the arrays.
//  - Motion (double): velocities and spins of a batch of listed contacts from per-particle rows
//    (pack_motion, one load per particle and a transpose).
//  - Sums (double): forces and torques summed per particle in 64-byte rows (PackedAccumulator).
// The packed copies and rows live in buffers of the calling thread that only grow.
#pragma once

#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "peendem/core/particles.hpp"

#if defined(__AVX512F__) && defined(__AVX512VL__) && defined(__FMA__)
#include <immintrin.h>
#define PEENDEM_AVX512_LISTING 1
#else
#define PEENDEM_AVX512_LISTING 0
#endif

// GCC 12 flags the intentionally undefined operands of its own _mm512_setzero_pd and friends
// as uninitialised when they are inlined; the warning is spurious.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

namespace peendem::detail {

/// Whether this translation unit has the AVX-512 listing for T.
template <class T>
inline constexpr bool avx512_listing_available =
    PEENDEM_AVX512_LISTING && (std::is_same_v<T, double> || std::is_same_v<T, float>);

#if PEENDEM_AVX512_LISTING

template <class T>
struct avx512_ops;

template <>
struct avx512_ops<double> {
  static constexpr std::size_t width = 8;
  using vec = __m512d;
  using mask = __mmask8;
  using index = __m256i;
  static mask valid(std::size_t n) noexcept {
    return n >= width ? mask(0xFF) : mask((1u << n) - 1u);
  }
  static index lane_numbers(std::uint32_t base) noexcept {
    return _mm256_add_epi32(_mm256_set1_epi32(int(base)),
                            _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  }
  static vec load(mask m, const double* p) noexcept { return _mm512_maskz_loadu_pd(m, p); }
  /// p[l] for the valid lanes l: the next of src's values where hit, else zero.
  static void expand_store(double* p, mask valid, mask hit, const double* src) noexcept {
    _mm512_mask_storeu_pd(p, valid, _mm512_maskz_expand_pd(hit, _mm512_loadu_pd(src)));
  }
  static vec sub(vec a, vec b) noexcept { return _mm512_sub_pd(a, b); }
  static vec add(vec a, vec b) noexcept { return _mm512_add_pd(a, b); }
  static vec mul(vec a, vec b) noexcept { return _mm512_mul_pd(a, b); }
  static vec fmadd(vec a, vec b, vec c) noexcept { return _mm512_fmadd_pd(a, b, c); }
  static vec fmsub(vec a, vec b, vec c) noexcept { return _mm512_fmsub_pd(a, b, c); }
  static mask positive(mask m, vec a) noexcept {
    return _mm512_mask_cmp_pd_mask(m, a, _mm512_setzero_pd(), _CMP_GT_OQ);
  }
  static void compress_store(double* p, mask m, vec a) noexcept {
    _mm512_storeu_pd(p, _mm512_maskz_compress_pd(m, a));
  }
  static void compress_store(std::uint32_t* p, mask m, index a) noexcept {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), _mm256_maskz_compress_epi32(m, a));
  }
  static std::size_t count(mask m) noexcept { return std::size_t(__builtin_popcount(unsigned(m))); }
};

template <>
struct avx512_ops<float> {
  static constexpr std::size_t width = 16;
  using vec = __m512;
  using mask = __mmask16;
  using index = __m512i;
  static mask valid(std::size_t n) noexcept {
    return n >= width ? mask(0xFFFF) : mask((1u << n) - 1u);
  }
  static index load_index(mask m, const std::uint32_t* p) noexcept {
    return _mm512_maskz_loadu_epi32(m, p);
  }
  static index lane_numbers(std::uint32_t base) noexcept {
    return _mm512_add_epi32(_mm512_set1_epi32(int(base)),
                            _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14,
                                              15));
  }
  static vec gather(mask m, index i, const float* p) noexcept {
    return _mm512_mask_i32gather_ps(_mm512_setzero_ps(), m, i, p, 4);
  }
  static vec load(mask m, const float* p) noexcept { return _mm512_maskz_loadu_ps(m, p); }
  static void expand_store(float* p, mask valid, mask hit, const float* src) noexcept {
    _mm512_mask_storeu_ps(p, valid, _mm512_maskz_expand_ps(hit, _mm512_loadu_ps(src)));
  }
  static vec sub(vec a, vec b) noexcept { return _mm512_sub_ps(a, b); }
  static vec add(vec a, vec b) noexcept { return _mm512_add_ps(a, b); }
  static vec mul(vec a, vec b) noexcept { return _mm512_mul_ps(a, b); }
  static vec fmadd(vec a, vec b, vec c) noexcept { return _mm512_fmadd_ps(a, b, c); }
  static vec fmsub(vec a, vec b, vec c) noexcept { return _mm512_fmsub_ps(a, b, c); }
  static mask positive(mask m, vec a) noexcept {
    return _mm512_mask_cmp_ps_mask(m, a, _mm512_setzero_ps(), _CMP_GT_OQ);
  }
  static void compress_store(float* p, mask m, vec a) noexcept {
    _mm512_storeu_ps(p, _mm512_maskz_compress_ps(m, a));
  }
  static void compress_store(std::uint32_t* p, mask m, index a) noexcept {
    _mm512_storeu_si512(p, _mm512_maskz_compress_epi32(m, a));
  }
  static std::size_t count(mask m) noexcept { return std::size_t(__builtin_popcount(unsigned(m))); }
};

/// The part of the listing after the geometry, for one batch of candidates k .. k + width - 1
/// (valid: those that exist; i, j: their particle indices; d, ri, rj: x_i - x_j and the radii):
/// the contact test with pair_contact_measure's roundings, fma(reach, reach, -fma(dz, dz,
/// fma(dy, dy, dx dx))), the contacts compressed into buf at `listed` with their history (read
/// from slots[q] + k) and, if pair_index, their positions in the candidate list; the batch's
/// contact mask kept for write_back_history. Returns the new count.
template <int HS, class T, class Buf>
[[gnu::always_inline]] inline std::size_t compress_contacts(
    typename avx512_ops<T>::mask valid, typename avx512_ops<T>::index i,
    typename avx512_ops<T>::index j, std::size_t k, const typename avx512_ops<T>::vec (&d)[3],
    typename avx512_ops<T>::vec ri, typename avx512_ops<T>::vec rj, Buf& buf,
    std::size_t listed, T* const* slots, std::size_t batch, bool pair_index) noexcept {
  using op = avx512_ops<T>;
  using mask = typename op::mask;
  const auto reach = op::add(ri, rj);
  const auto dd = op::fmadd(d[2], d[2], op::fmadd(d[1], d[1], op::mul(d[0], d[0])));
  const mask hit = op::positive(valid, op::fmsub(reach, reach, dd));
  op::compress_store(buf.first + listed, hit, i);
  op::compress_store(buf.second + listed, hit, j);
  if (pair_index)
    op::compress_store(buf.pair + listed, hit, op::lane_numbers(std::uint32_t(k)));
  for (int c = 0; c < 3; ++c) op::compress_store(buf.d[c] + listed, hit, d[c]);
  op::compress_store(buf.ri + listed, hit, ri);
  op::compress_store(buf.rj + listed, hit, rj);
  if constexpr (HS > 0) {
    for (int q = 0; q < HS; ++q)
      op::compress_store(buf.history[q] + listed, hit, op::load(valid, slots[q] + k));
    buf.batch_hits[batch] = hit;
  }
  return listed + op::count(hit);
}

/// Writes the history of the chunk's m candidates (from k0) back after the law: the contacts'
/// new values from the lane buffers, expanded to their candidates' places, and zero for the
/// others (the reset of pairs not in contact), in whole-batch stores.
template <int HS, class T, class Buf>
[[gnu::always_inline]] inline void write_back_history(const Buf& buf, std::size_t k0,
                                                      std::size_t m, T* const* slots) noexcept {
  using op = avx512_ops<T>;
  std::size_t listed = 0;
  for (std::size_t l = 0; l < m; l += op::width) {
    const auto hit = typename op::mask(buf.batch_hits[l / op::width]);
    for (int q = 0; q < HS; ++q)
      op::expand_store(slots[q] + k0 + l, op::valid(m - l), hit, buf.history[q] + listed);
    listed += op::count(hit);
  }
}

/// Lists the contacts among candidates k0 .. k0 + m - 1 (first/second: unit-stride index
/// arrays) into buf's first, second, pair, d, ri, rj and, for HS > 0, history lanes (read from
/// `slots[q] + k0`); returns how many. Positions and radii gathered from the unit-stride arrays
/// x, y, z, r (the float path; double reads the packed copy, list_contacts_packed).
template <int HS, class T, class Buf>
[[gnu::always_inline]] inline std::size_t list_contacts_avx512(
    const T* const (&x)[3], const T* r, const std::uint32_t* first, const std::uint32_t* second,
    std::size_t k0, std::size_t m, Buf& buf, T* const* slots, bool pair_index) noexcept {
  using op = avx512_ops<T>;
  std::size_t listed = 0;
  for (std::size_t l = 0; l < m; l += op::width) {
    const auto valid = op::valid(m - l);
    const auto i = op::load_index(valid, first + k0 + l);
    const auto j = op::load_index(valid, second + k0 + l);
    typename op::vec d[3];
    for (int c = 0; c < 3; ++c) d[c] = op::sub(op::gather(valid, i, x[c]), op::gather(valid, j, x[c]));
    listed = compress_contacts<HS>(valid, i, j, k0 + l, d, op::gather(valid, i, r),
                                   op::gather(valid, j, r), buf, listed, slots, l / op::width,
                                   pair_index);
  }
  return listed;
}

/// A buffer of the calling thread, one per Tag, grown to at least n numbers (the new ones zero)
/// and never shrunk.
template <class Tag>
double* thread_buffer(std::size_t n) {
  thread_local aligned_vector<double> buffer;
  if (buffer.size() < n) buffer.resize(n, 0.0);
  return buffer.data();
}

/// Positions and radius of particles 0 .. n - 1 packed as x, y, z, r (32 bytes per particle),
/// so one 256-bit load fetches what the contact test needs of a particle. Rebuilt per call.
inline const double* pack_xyzr(const double* const (&x)[3], const double* r, std::size_t n) {
  struct Tag;
  double* out = thread_buffer<Tag>(4 * n);
  for (std::size_t i = 0; i < n; ++i) {
    out[4 * i] = x[0][i], out[4 * i + 1] = x[1][i], out[4 * i + 2] = x[2][i];
    out[4 * i + 3] = r[i];
  }
  return out;
}

/// x, y, z and r of the 8 particles idx[0..7] as four batches, lane l = particle idx[l]: eight
/// 256-bit loads from the packed array and a 4 x 8 transpose (12 shuffles).
[[gnu::always_inline]] inline void load_xyzr8(const double* packed, const std::uint32_t* idx,
                                              __m512d& x, __m512d& y, __m512d& z, __m512d& r) {
  auto row = [&](int l) { return _mm256_load_pd(packed + 4 * std::size_t(idx[l])); };
  auto join = [](__m256d lo, __m256d hi) {
    return _mm512_insertf64x4(_mm512_castpd256_pd512(lo), hi, 1);
  };
  // t0 = [p0 | p2], t1 = [p1 | p3], t2 = [p4 | p6], t3 = [p5 | p7] (p = x y z r)
  const __m512d t0 = join(row(0), row(2)), t1 = join(row(1), row(3));
  const __m512d t2 = join(row(4), row(6)), t3 = join(row(5), row(7));
  // u0 = [x0 x1 | z0 z1 | x2 x3 | z2 z3], u1 = [y0 y1 | r0 r1 | y2 y3 | r2 r3], u2, u3 for 4..7
  const __m512d u0 = _mm512_unpacklo_pd(t0, t1), u1 = _mm512_unpackhi_pd(t0, t1);
  const __m512d u2 = _mm512_unpacklo_pd(t2, t3), u3 = _mm512_unpackhi_pd(t2, t3);
  x = _mm512_shuffle_f64x2(u0, u2, 0x88), z = _mm512_shuffle_f64x2(u0, u2, 0xDD);
  y = _mm512_shuffle_f64x2(u1, u3, 0x88), r = _mm512_shuffle_f64x2(u1, u3, 0xDD);
}

/// list_contacts_avx512 for double from the packed x, y, z, r array (pack_xyzr).
template <int HS, class Buf>
[[gnu::always_inline]] inline std::size_t list_contacts_packed(
    const double* packed, const std::uint32_t* first, const std::uint32_t* second,
    std::size_t k0, std::size_t m, Buf& buf, double* const* slots, bool pair_index) noexcept {
  using op = avx512_ops<double>;
  const auto load8 = [](const std::uint32_t* p) {
    return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
  };
  std::size_t listed = 0;
  for (std::size_t l = 0; l < m; l += 8) {
    const auto valid = op::valid(m - l);
    const std::uint32_t* fi = first + k0 + l;
    const std::uint32_t* si = second + k0 + l;
    alignas(32) std::uint32_t tail_i[8], tail_j[8];
    if (m - l < 8) {  // the chunk's last candidates: lanes past them repeat the first
      for (std::size_t q = 0; q < 8; ++q)
        tail_i[q] = fi[q < m - l ? q : 0], tail_j[q] = si[q < m - l ? q : 0];
      fi = tail_i, si = tail_j;
    }
    __m512d xi, yi, zi, ri, xj, yj, zj, rj;
    load_xyzr8(packed, fi, xi, yi, zi, ri);
    load_xyzr8(packed, si, xj, yj, zj, rj);
    const __m512d d[3] = {_mm512_sub_pd(xi, xj), _mm512_sub_pd(yi, yj), _mm512_sub_pd(zi, zj)};
    listed = compress_contacts<HS>(valid, load8(fi), load8(si), k0 + l, d, ri, rj, buf, listed,
                                   slots, l / 8, pair_index);
  }
  return listed;
}

/// Velocities (and, with Spin, angular velocities) of particles 0 .. n - 1 packed per particle:
/// v_x v_y v_z 0 (32 bytes), or v_x v_y v_z w_x w_y w_z 0 0 (64 bytes). Buffer as pack_xyzr's.
template <bool Spin>
const double* pack_motion(const double* const (&v)[3], const double* const (&w)[3],
                          std::size_t n) {
  constexpr std::size_t row = Spin ? 8 : 4;
  struct Tag;
  double* out = thread_buffer<Tag>(row * n);
  for (std::size_t i = 0; i < n; ++i) {
    double* r = out + row * i;
    r[0] = v[0][i], r[1] = v[1][i], r[2] = v[2][i];
    if constexpr (Spin) r[3] = w[0][i], r[4] = w[1][i], r[5] = w[2][i];
  }
  return out;
}

/// The 8 x 8 transpose of eight batches of 8 doubles (rows become columns), 24 shuffles.
[[gnu::always_inline]] inline void transpose8(__m512d (&a)[8]) noexcept {
  __m512d t[8];
  for (int k = 0; k < 4; ++k) {  // pairs of lanes: t[2k] = (a[2k]_0 a[2k+1]_0 a[2k]_2 ...)
    t[2 * k] = _mm512_unpacklo_pd(a[2 * k], a[2 * k + 1]);
    t[2 * k + 1] = _mm512_unpackhi_pd(a[2 * k], a[2 * k + 1]);
  }
  __m512d u[8];
  for (int k = 0; k < 2; ++k)  // 128-bit blocks 0, 2 of rows 4k.. with those of 4k+2..
    for (int h = 0; h < 2; ++h) {
      u[4 * k + h] = _mm512_shuffle_f64x2(t[4 * k + h], t[4 * k + 2 + h], 0x88);
      u[4 * k + 2 + h] = _mm512_shuffle_f64x2(t[4 * k + h], t[4 * k + 2 + h], 0xDD);
    }
  // u[0] = rows 0-3 lane pairs (0,1)(4,5)... ; final: 256-bit halves
  a[0] = _mm512_shuffle_f64x2(u[0], u[4], 0x88), a[4] = _mm512_shuffle_f64x2(u[0], u[4], 0xDD);
  a[1] = _mm512_shuffle_f64x2(u[1], u[5], 0x88), a[5] = _mm512_shuffle_f64x2(u[1], u[5], 0xDD);
  a[2] = _mm512_shuffle_f64x2(u[2], u[6], 0x88), a[6] = _mm512_shuffle_f64x2(u[2], u[6], 0xDD);
  a[3] = _mm512_shuffle_f64x2(u[3], u[7], 0x88), a[7] = _mm512_shuffle_f64x2(u[3], u[7], 0xDD);
}

/// Velocities (and spins) of the particles idx[0..7] from pack_motion's rows, lane l = idx[l].
template <bool Spin>
[[gnu::always_inline]] inline void load_motion8(const double* packed, const std::uint32_t* idx,
                                                __m512d (&v)[3], __m512d (&w)[3]) noexcept {
  if constexpr (Spin) {
    __m512d r[8];
    for (int l = 0; l < 8; ++l) r[l] = _mm512_load_pd(packed + 8 * std::size_t(idx[l]));
    transpose8(r);
    for (int c = 0; c < 3; ++c) v[c] = r[c], w[c] = r[3 + c];
  } else {
    __m512d unused;
    load_xyzr8(packed, idx, v[0], v[1], v[2], unused);
  }
}

/// Forces and torques of a pass summed per particle in rows of 8 doubles (F_x F_y F_z T_x T_y
/// T_z 0 0): one 512-bit read-modify-write per particle and pair instead of six scalar ones,
/// and added to the particles' unit-stride arrays at the end (flush). Each particle's row sums
/// its pairs in pair order, then the sum is added to the particle (not the partial sums one by
/// one: the same sums to rounding, and the same on every run). The rows live in a buffer of the
/// calling thread that only grows and is left zero by each flush.
class PackedAccumulator {
public:
  explicit PackedAccumulator(std::size_t particles)
      : n_(particles), data_(thread_buffer<PackedAccumulator>(8 * particles)) {}

  /// Adds the W = 8 lanes of a block (count of them in contact): force on i, -force on j,
  /// torques on i and j (torque arrays ignored when Torques is false).
  template <bool Torques, class Out>
  [[gnu::always_inline]] void add(const std::uint32_t* first, const std::uint32_t* second,
                                  std::size_t count, const Out& out) noexcept {
    const __m512d zero = _mm512_setzero_pd();
    __m512d ri[8], rj[8];
    for (int c = 0; c < 3; ++c) {
      ri[c] = _mm512_load_pd(out.force[c]);
      rj[c] = _mm512_sub_pd(zero, ri[c]);
      ri[3 + c] = Torques ? _mm512_load_pd(out.torque_i[c]) : zero;
      rj[3 + c] = Torques ? _mm512_load_pd(out.torque_j[c]) : zero;
    }
    ri[6] = ri[7] = rj[6] = rj[7] = zero;
    transpose8(ri);
    transpose8(rj);
    for (std::size_t l = 0; l < count; ++l) {
      double* a = data_ + 8 * std::size_t(first[l]);
      _mm512_store_pd(a, _mm512_add_pd(_mm512_load_pd(a), ri[l]));
      double* b = data_ + 8 * std::size_t(second[l]);
      _mm512_store_pd(b, _mm512_add_pd(_mm512_load_pd(b), rj[l]));
    }
  }

  /// Adds the rows to the particles' arrays (force, and torque when Torques) and zeroes them.
  template <bool Torques>
  void flush(double* const (&force)[3], double* const (&torque)[3]) noexcept {
    const __m512d zero = _mm512_setzero_pd();
    std::size_t p = 0;
    for (; p + 8 <= n_; p += 8) {
      __m512d r[8];
      for (int l = 0; l < 8; ++l) {
        r[l] = _mm512_load_pd(data_ + 8 * (p + l));
        _mm512_store_pd(data_ + 8 * (p + l), zero);
      }
      transpose8(r);
      for (int c = 0; c < 3; ++c) {
        _mm512_storeu_pd(force[c] + p, _mm512_add_pd(_mm512_loadu_pd(force[c] + p), r[c]));
        if constexpr (Torques)
          _mm512_storeu_pd(torque[c] + p,
                           _mm512_add_pd(_mm512_loadu_pd(torque[c] + p), r[3 + c]));
      }
    }
    for (; p < n_; ++p) {
      double* a = data_ + 8 * p;
      for (int c = 0; c < 3; ++c) {
        force[c][p] += a[c];
        if constexpr (Torques) torque[c][p] += a[3 + c];
      }
      _mm512_store_pd(a, zero);
    }
  }

private:
  std::size_t n_;
  double* data_;
};

#endif  // PEENDEM_AVX512_LISTING

}  // namespace peendem::detail

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
