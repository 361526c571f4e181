// peendem/contact/pair_loop.hpp: the pair-force loop. Over a list of candidate pairs (i, j) it
// evaluates any ContactLaw, in xsimd batches or one pair at a time, and adds the forces and
// torques to the particles. SI units (m, m/s, rad/s, N, N m, s).
//
// One text serves both paths: detail::pair_block<S> builds ContactKinematics<S> for S = T (one
// pair) or S = xsimd::batch<T, Arch> (a batch of pairs) and calls the law's evaluate<S>; the
// batch path differs only in how lanes are loaded and stored. Per pair, as in
// integrate/binary_impact.hpp:
//   n = (x_i - x_j) / |x_i - x_j|  (+z when the centres coincide)   delta = r_i + r_j - |x_i - x_j|
//   a_i = r_i - delta/2, a_j = r_j - delta/2   (lever arms of the contact point)
//   v = v_i - v_j - (a_i w_i + a_j w_j) x n     (velocity of i's contact point relative to j's)
//   F_i = F, F_j = -F,  T_i = -a_i (n x F_t),  T_j = -a_j (n x F_t)
// Pairs with delta <= 0 exert nothing and their history is reset to zero.
//
// Per chunk of candidates, a scalar contact test lists the pairs in contact without branches;
// their data are then gathered by scalar loads into unit-stride lane buffers (faster than
// hardware gathers on the machines measured, benchmarks/contact_kernels/RESULTS.md), so the
// batches of the law are aligned loads with every lane a contact (pair_loop below).
// Accumulation is conflict-free by construction: each batch's results are added to the
// particles by a scalar pass over its lanes in pair order (DirectAccumulator), so the sums are
// the same as the scalar loop's and deterministic.
//
// The particles are reached through the ParticleAccess concept, so a host solver's own arrays
// (any layout) are used in place; ParticleStore is one model (StoreAccess), StridedParticles
// covers array-of-structs and structure-of-arrays hosts.
#pragma once

#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <utility>
#include <xsimd/xsimd.hpp>

#include "peendem/contact/contact_law.hpp"
#include "peendem/contact/detail/avx512_passes.hpp"
#include "peendem/core/error.hpp"
#include "peendem/core/lanes.hpp"
#include "peendem/core/particles.hpp"

PEENDEM_INTRINSIC_WARNINGS_OFF  // (core/lanes.hpp)

// The hot helpers must be inlined into the loop (batches kept in registers); GCC's heuristics
// otherwise outline some of them and pass batches through memory.
#if defined(__GNUC__)
#define PEENDEM_PAIR_INLINE [[gnu::always_inline]] inline
#else
#define PEENDEM_PAIR_INLINE inline
#endif

namespace peendem {

// ---------------------------------------------------------------------------------------------
// Particle access

/// What the pair loop needs from a particle container: per-index reads of position, velocity,
/// angular velocity and radius, and accumulation of force and torque.
template <class A>
concept ParticleAccess = requires(A& a, const A& ca, std::size_t i,
                                  const Vec3<typename A::scalar_type>& v) {
  typename A::scalar_type;
  { ca.position(i) } -> std::same_as<Vec3<typename A::scalar_type>>;
  { ca.velocity(i) } -> std::same_as<Vec3<typename A::scalar_type>>;
  { ca.angular_velocity(i) } -> std::same_as<Vec3<typename A::scalar_type>>;
  { ca.radius(i) } -> std::convertible_to<typename A::scalar_type>;
  a.add_force(i, v);
  a.add_torque(i, v);
};

/// Unit-stride component arrays of a ParticleAccess that has them (optional `soa()`).
template <class T>
struct SoaArrays {
  const T* position[3];
  const T* velocity[3];
  const T* angular_velocity[3];
  const T* radius;
};
template <class A>
concept HasSoaArrays = requires(const A& a) {
  { a.soa() } -> std::same_as<SoaArrays<typename A::scalar_type>>;
};

/// Unit-stride force and torque arrays of a ParticleAccess that has them (optional
/// `soa_outputs()`): lets the AVX-512 loop add its per-particle sums in batches.
template <class T>
struct SoaOutputs {
  T* force[3];
  T* torque[3];
};
template <class A>
concept HasSoaOutputs = requires(const A& a) {
  { a.soa_outputs() } -> std::same_as<SoaOutputs<typename A::scalar_type>>;
};

/// The number of particles of a ParticleAccess that knows it (optional `size()`): every pair
/// index must be below it. Lets the AVX-512 loop size its per-particle rows without a pass over
/// the pair list.
template <class A>
concept HasParticleCount = requires(const A& a) {
  { a.size() } -> std::convertible_to<std::size_t>;
};

/// ParticleStore as a ParticleAccess (pointers taken at construction: do not add or remove
/// particles while it is in use).
template <class T>
class StoreAccess {
public:
  using scalar_type = T;
  explicit StoreAccess(ParticleStore<T>& s)
      : x_{s.position.x(), s.position.y(), s.position.z()},
        v_{s.velocity.x(), s.velocity.y(), s.velocity.z()},
        w_{s.angular_velocity.x(), s.angular_velocity.y(), s.angular_velocity.z()},
        f_{s.force.x(), s.force.y(), s.force.z()},
        t_{s.torque.x(), s.torque.y(), s.torque.z()},
        r_(s.radius()), n_(s.size()) {}

  /// Particles in the store (HasParticleCount).
  std::size_t size() const noexcept { return n_; }

  Vec3<T> position(std::size_t i) const noexcept { return {x_[0][i], x_[1][i], x_[2][i]}; }
  Vec3<T> velocity(std::size_t i) const noexcept { return {v_[0][i], v_[1][i], v_[2][i]}; }
  Vec3<T> angular_velocity(std::size_t i) const noexcept { return {w_[0][i], w_[1][i], w_[2][i]}; }
  T radius(std::size_t i) const noexcept { return r_[i]; }
  void add_force(std::size_t i, const Vec3<T>& f) noexcept {
    f_[0][i] += f.x, f_[1][i] += f.y, f_[2][i] += f.z;
  }
  /// Unit-stride component arrays: lets the batch loop use hardware gathers (SoaArrays).
  SoaArrays<T> soa() const noexcept {
    return {{x_[0], x_[1], x_[2]}, {v_[0], v_[1], v_[2]}, {w_[0], w_[1], w_[2]}, r_};
  }
  void add_torque(std::size_t i, const Vec3<T>& t) noexcept {
    t_[0][i] += t.x, t_[1][i] += t.y, t_[2][i] += t.z;
  }
  /// Unit-stride force and torque arrays (SoaOutputs).
  SoaOutputs<T> soa_outputs() const noexcept {
    return {{f_[0], f_[1], f_[2]}, {t_[0], t_[1], t_[2]}};
  }

private:
  const T* x_[3];
  const T* v_[3];
  const T* w_[3];
  T* f_[3];
  T* t_[3];
  const T* r_;
  std::size_t n_;
};

/// One number per particle at `base + i * stride_bytes`.
template <class T>
struct StridedScalar {
  T* base = nullptr;
  std::ptrdiff_t stride_bytes = sizeof(T);
  T& operator[](std::size_t i) const noexcept {
    using byte = std::conditional_t<std::is_const_v<T>, const char, char>;
    return *reinterpret_cast<T*>(reinterpret_cast<byte*>(base) +
                                 static_cast<std::ptrdiff_t>(i) * stride_bytes);
  }
};

/// Three components per particle, each its own StridedScalar.
template <class T>
struct StridedVec3 {
  StridedScalar<T> x, y, z;
  Vec3<std::remove_const_t<T>> get(std::size_t i) const noexcept { return {x[i], y[i], z[i]}; }
  void add(std::size_t i, const Vec3<std::remove_const_t<T>>& v) const noexcept {
    x[i] += v.x, y[i] += v.y, z[i] += v.z;
  }
};

/// xyz stored together (array of structs): components at xyz, xyz+1, xyz+2, next particle
/// `stride_bytes` further.
template <class T>
StridedVec3<T> interleaved_vec3(T* xyz, std::ptrdiff_t stride_bytes) noexcept {
  return {{xyz, stride_bytes}, {xyz + 1, stride_bytes}, {xyz + 2, stride_bytes}};
}
/// One array per component (structure of arrays).
template <class T>
StridedVec3<T> separate_vec3(T* x, T* y, T* z) noexcept {
  return {{x, sizeof(T)}, {y, sizeof(T)}, {z, sizeof(T)}};
}

/// A host's particle arrays, any strides, used in place.
template <class T>
struct StridedParticles {
  using scalar_type = T;
  StridedVec3<const T> positions, velocities, angular_velocities;
  StridedScalar<const T> radii;
  StridedVec3<T> forces, torques;

  Vec3<T> position(std::size_t i) const noexcept { return positions.get(i); }
  Vec3<T> velocity(std::size_t i) const noexcept { return velocities.get(i); }
  Vec3<T> angular_velocity(std::size_t i) const noexcept { return angular_velocities.get(i); }
  T radius(std::size_t i) const noexcept { return radii[i]; }
  void add_force(std::size_t i, const Vec3<T>& f) const noexcept { forces.add(i, f); }
  void add_torque(std::size_t i, const Vec3<T>& t) const noexcept { torques.add(i, t); }
};

static_assert(ParticleAccess<StoreAccess<double>>);
static_assert(ParticleAccess<StridedParticles<float>>);

// ---------------------------------------------------------------------------------------------
// Pairs, history, per-pair results

/// Candidate pairs as two index sequences: pair k is (first[k * stride], second[k * stride]).
/// stride 1: two parallel arrays (spatial's PairView); stride 2: an array of {i, j} records, as
/// many host codes keep them. i-major order is fastest; any order is valid.
struct PairList {
  const std::uint32_t* first = nullptr;
  const std::uint32_t* second = nullptr;
  std::size_t size = 0;
  std::ptrdiff_t stride = 1;
  [[nodiscard]] std::uint32_t first_at(std::size_t k) const noexcept {
    return first[static_cast<std::ptrdiff_t>(k) * stride];
  }
  [[nodiscard]] std::uint32_t second_at(std::size_t k) const noexcept {
    return second[static_cast<std::ptrdiff_t>(k) * stride];
  }
};
/// From any pair source with first_data(), second_data() and size() (spatial's PairView).
template <class P>
  requires requires(const P& p) {
    { p.first_data() } -> std::convertible_to<const std::uint32_t*>;
    { p.second_data() } -> std::convertible_to<const std::uint32_t*>;
    { p.size() } -> std::convertible_to<std::size_t>;
  }
PairList pair_list(const P& p) {
  return {p.first_data(), p.second_data(), p.size()};
}

/// How a tangential law's History<S> maps to scalar slots stored per pair. Specialise it for a
/// new tangential law with history.
template <class Tangential>
struct HistorySlots;

template <>
struct HistorySlots<NoTangential> {
  static constexpr int count = 0;
  template <class S>
  static NoTangential::History<S> from_slots(const S*) {
    return {};
  }
  template <class S>
  static void to_slots(const NoTangential::History<S>&, S*) {}
};

template <>
struct HistorySlots<MindlinTangential> {
  static constexpr int count = 3;  // spring x, y, z (m)
  template <class S>
  static MindlinTangential::History<S> from_slots(const S* s) {
    return {{s[0], s[1], s[2]}};
  }
  template <class S>
  static void to_slots(const MindlinTangential::History<S>& h, S* s) {
    s[0] = h.spring.x, s[1] = h.spring.y, s[2] = h.spring.z;
  }
};

/// Per-pair history of a tangential law, slot-major (slot s of pair k at slot(s)[k]), indexed by
/// the pair's position in the list. The host keeps it in step with its pair list (e.g. with
/// spatial's match_pairs across rebuilds); new pairs start at zero.
template <class T, class Tangential>
class PairHistory {
public:
  static constexpr int slot_count = HistorySlots<Tangential>::count;

  PairHistory() = default;
  explicit PairHistory(std::size_t pairs) { resize(pairs); }

  /// Holds `pairs` pairs, all at zero history.
  void resize(std::size_t pairs) {
    size_ = pairs;
    capacity_ = (pairs + 15) / 16 * 16;  // keeps each slot 64-byte aligned
    data_.assign(static_cast<std::size_t>(slot_count) * capacity_, T(0));
  }
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  T* slot(int s) noexcept { return data_.data() + static_cast<std::size_t>(s) * capacity_; }
  const T* slot(int s) const noexcept {
    return data_.data() + static_cast<std::size_t>(s) * capacity_;
  }
  /// History of pair k.
  typename Tangential::template History<T> get(std::size_t k) const {
    T values[slot_count > 0 ? slot_count : 1];
    for (int s = 0; s < slot_count; ++s) values[s] = slot(s)[k];
    return HistorySlots<Tangential>::from_slots(values);
  }

private:
  aligned_vector<T> data_;
  std::size_t capacity_ = 0;
  std::size_t size_ = 0;
};

/// Per-pair results, component-major: force on i (j gets -force), torque on i, torque on j.
template <class T>
struct PairForces {
  aligned_vector<T> force[3], torque_first[3], torque_second[3];
  void resize(std::size_t pairs) {
    for (int c = 0; c < 3; ++c) {
      force[c].assign(pairs, T(0));
      torque_first[c].assign(pairs, T(0));
      torque_second[c].assign(pairs, T(0));
    }
  }
  [[nodiscard]] std::size_t size() const noexcept { return force[0].size(); }
};

// ---------------------------------------------------------------------------------------------
// Lanes

/// How a batch's lanes are filled from particles that expose unit-stride arrays (soa()):
/// scalar loads into a lane buffer, or the architecture's gather instruction. Other particle
/// containers always use scalar loads.
enum class gather_mode { scalar_loads, hardware };

/// One pair at a time (S = T).
struct scalar_lanes {
  static constexpr gather_mode gather = gather_mode::scalar_loads;
};
/// xsimd batches of the given architecture (compiled for it: see RESULTS.md for dispatch).
template <class Arch = xsimd::default_arch, gather_mode Gather = gather_mode::scalar_loads>
struct simd_lanes {
  static constexpr gather_mode gather = Gather;
};

namespace detail {

template <class Lanes, class T>
struct lane_type;
template <class T>
struct lane_type<scalar_lanes, T> {
  using type = T;
};
template <class Arch, gather_mode G, class T>
struct lane_type<simd_lanes<Arch, G>, T> {
  using type = xsimd::batch<T, Arch>;
};

template <class Lanes>
struct lanes_arch {
  using type = void;
};
template <class Arch, gather_mode G>
struct lanes_arch<simd_lanes<Arch, G>> {
  using type = Arch;
};

/// Whether pass 1 (and the geometry and history of pass 1b) runs as the AVX-512 listing
/// (detail/avx512_passes.hpp): batch lanes of an AVX-512 architecture in a translation unit
/// compiled for it, over particles with unit-stride arrays.
template <class Lanes, class T, class Access>
inline constexpr bool vector_listing = [] {
  using Arch = typename lanes_arch<Lanes>::type;
  if constexpr (std::is_void_v<Arch>) return false;
  else return std::is_base_of_v<xsimd::avx512f, Arch> && HasSoaArrays<Access> &&
              avx512_listing_available<T>;
}();

template <class S>
struct lane_io {
  static constexpr std::size_t width = 1;
  static S load(const S* p) noexcept { return *p; }
  static void store(S* p, const S& v) noexcept { *p = v; }
};
template <class T, class A>
struct lane_io<xsimd::batch<T, A>> {
  using B = xsimd::batch<T, A>;
  static constexpr std::size_t width = B::size;
  static B load(const T* p) noexcept { return B::load_aligned(p); }
  static void store(T* p, const B& v) noexcept { v.store_aligned(p); }
};

template <class S, class T>
PEENDEM_PAIR_INLINE ContactCoefficients<S> broadcast(const ContactCoefficients<T>& c) {
  return {S(c.stiffness),      S(c.sqrt_mass_stiffness), S(c.normal_damping),
          S(c.shear_stiffness_factor), S(c.effective_mass), S(c.tangential_damping),
          S(c.friction)};
}

/// Per-pair results of one block of W pairs.
template <class T, std::size_t W>
struct BlockOutput {
  alignas(64) T force[3][W], torque_i[3][W], torque_j[3][W];
};

/// What the physics of a block of pairs reads, one lane per pair: relative position and
/// velocity (i minus j), radii, angular velocities.
template <class S>
struct RelativeLanes {
  Vec3<S> d, dv, wi, wj;
  S ri, rj;
};

/// Which particle fields a pass reads.
template <bool Velocity, bool Rotation>
struct fields {
  static constexpr bool velocity = Velocity;
  static constexpr bool tangential = Rotation;
};
using geometry_fields = fields<false, false>;
template <class Law>
struct law_needs {
  using Tangential = typename Law::tangential_law;
  /// Rotation enters only the tangential part ((w x n) . n = 0), velocity only damping and it.
  static constexpr bool tangential = !std::is_same_v<Tangential, NoTangential>;
  static constexpr bool velocity = Law::damping_rule::damped || tangential;
  using type = fields<velocity, tangential>;
};

/// Unit normal from j to i (+z when the centres coincide) and overlap delta.
template <class S>
struct PairGeometry {
  Vec3<S> normal;
  S overlap;
};
template <class S>
PEENDEM_PAIR_INLINE PairGeometry<S> pair_geometry(const RelativeLanes<S>& in) {
  using std::sqrt;
  const S zero(0), one(1);
  const S dist = sqrt(dot(in.d, in.d));
  const auto apart = dist > zero;
  const S inv_dist = one / select(apart, dist, one);
  return {select(apart, inv_dist * in.d, Vec3<S>{zero, zero, one}), in.ri + in.rj - dist};
}

/// Contact test of the first pass, (r_i + r_j)^2 - |d|^2 > 0: the sign of delta without the
/// square root. At the touch (|delta| of an ulp) it may decide differently from delta > 0; the
/// contact dropped or kept there carries no elastic force. Scalar and batch paths share this
/// (scalar) pass, so both list exactly the same pairs.
/// The roundings are spelled out (fused multiply-adds where the target has them) so that the
/// vector test of the AVX-512 listing below decides exactly as this one.
template <class T>
PEENDEM_PAIR_INLINE T pair_contact_measure(const Vec3<T>& d, T ri, T rj) {
  const T reach = ri + rj;
#if defined(__FMA__)
  return std::fma(reach, reach, -std::fma(d.z, d.z, std::fma(d.y, d.y, d.x * d.x)));
#else
  return reach * reach - (d.z * d.z + (d.y * d.y + d.x * d.x));
#endif
}

/// The physics of a block of pairs, written once over S (T or a batch).
template <class S, class Law, class T, std::size_t W>
PEENDEM_PAIR_INLINE void pair_block(const Law& law, const ContactCoefficients<S>& c,
                                    const RelativeLanes<S>& in,
                                    typename Law::template History<S>& history, S dt,
                                    BlockOutput<T, W>& out) {
  using io = lane_io<S>;
  using need = law_needs<Law>;
  auto store3 = [](T (&a)[3][W], const Vec3<S>& v) {
    io::store(a[0], v.x), io::store(a[1], v.y), io::store(a[2], v.z);
  };
  const S zero(0);
  const Vec3<S> zero3{zero, zero, zero};
  const auto [n, overlap] = pair_geometry(in);
  const auto touching = overlap > zero;

  Vec3<S> v = zero3;
  if constexpr (need::velocity) v = in.dv;
  S arm_i = zero, arm_j = zero;
  if constexpr (need::tangential) {
    arm_i = in.ri - S(0.5) * overlap;
    arm_j = in.rj - S(0.5) * overlap;
    v = v - cross(arm_i * in.wi + arm_j * in.wj, n);
  }
  const ContactKinematics<S> kin{overlap, n, v};
  const auto f = law.evaluate(c, kin, history, dt);
  store3(out.force, select(touching, f.total, zero3));
  if constexpr (need::tangential) {
    const Vec3<S> n_x_ft = cross(n, select(touching, f.tangential, zero3));
    store3(out.torque_i, -arm_i * n_x_ft);
    store3(out.torque_j, -arm_j * n_x_ft);
  }
  if constexpr (Law::needs_history) {
    using slots = HistorySlots<typename Law::tangential_law>;
    S h[slots::count];
    slots::to_slots(history, h);
    for (auto& x : h) x = select(touching, x, zero);
    history = slots::from_slots(static_cast<const S*>(h));
  }
}

/// Hides a loop counter from the optimiser (no instruction): keeps GCC from vectorising the
/// scalar passes with emulated gathers, which spills registers and ran 1.5x slower.
PEENDEM_PAIR_INLINE void opaque(std::size_t& l) noexcept {
#if defined(__GNUC__)
  asm("" : "+r"(l));
#else
  (void)l;
#endif
}

/// Candidate pairs per chunk of the loop. The lanes a chunk lists (about 40 % of it in a dense
/// packing) stay in L1; each chunk pads its last block, so longer chunks waste fewer lanes: 512
/// ran 3 % faster than 256 (Hertz + Tsuji and Hertz-Mindlin at 1e4, double), 1024 no faster.
/// The lane buffers live on the stack: about 85 KB for Hertz-Mindlin in double (and 4.6 KB for
/// the results of the blocks not yet emitted, tangential_emit_group).
inline constexpr std::size_t pair_chunk = 512;
/// Room past the listed contacts for the padding lanes of the last block (the widest batch).
inline constexpr std::size_t lane_pad = 64;
/// With a tangential law, pass 2 runs the law on this many blocks before handing their results
/// on (emit) in one go, instead of each block's right after it: the accumulation's
/// read-modify-writes of particle rows (an i-major list revisits a particle in the next block)
/// then no longer sit in the law's loop. Hertz-Mindlin at 1e4 ran 6-9 % faster with 8 (the whole
/// chunk, 16 and 32 no faster than 8); Hertz + Tsuji did not gain and keeps emitting per block.
inline constexpr std::size_t tangential_emit_group = 8;

/// The listed contacts of one chunk as unit-stride lane buffers (structure of arrays), filled by
/// scalar loads in pass 1b and read by aligned batch loads in pass 2. Arrays a law does not need
/// have one element.
template <class T, class Need, int HistorySlotCount>
struct ChunkLanes {
  static constexpr std::size_t N = pair_chunk + lane_pad;
  static constexpr std::size_t NV = Need::velocity ? N : 1;
  static constexpr std::size_t NW = Need::tangential ? N : 1;
  static constexpr std::size_t NH = HistorySlotCount > 0 ? N : 1;
  static constexpr int HS = HistorySlotCount > 0 ? HistorySlotCount : 1;
  alignas(64) std::uint32_t first[N], second[N], pair[N];
  alignas(64) T d[3][N];
  alignas(64) T ri[N], rj[N];
  alignas(64) T dv[3][NV];
  alignas(64) T wi[3][NW], wj[3][NW];
  alignas(64) T history[HS][NH];
  /// Contact mask of each batch of candidates (the AVX-512 listing with history).
  std::uint16_t batch_hits[HistorySlotCount > 0 ? pair_chunk / 8 : 1];
};

/// Lanes of the block starting at listed contact b (aligned loads from the chunk buffers).
template <class S, class Need, class Buf>
PEENDEM_PAIR_INLINE RelativeLanes<S> load_relative(const Buf& buf, std::size_t b) {
  using io = lane_io<S>;
  auto load3 = [&](const auto& a) { return Vec3<S>{io::load(a[0] + b), io::load(a[1] + b), io::load(a[2] + b)}; };
  RelativeLanes<S> l;
  l.d = load3(buf.d);
  l.ri = io::load(buf.ri + b), l.rj = io::load(buf.rj + b);
  if constexpr (Need::velocity) l.dv = load3(buf.dv);
  if constexpr (Need::tangential) l.wi = load3(buf.wi), l.wj = load3(buf.wj);
  return l;
}

/// Hardware gathers (gather_mode::hardware) of the velocities and spins of a full block from
/// unit-stride arrays; positions and radii still come from the chunk buffers.
template <class B, class Need, class T>
PEENDEM_PAIR_INLINE void gather_motion(const SoaArrays<T>& a, const std::uint32_t* first,
                                       const std::uint32_t* second, RelativeLanes<B>& l) {
  using A = typename B::arch_type;
  using index_type = std::conditional_t<sizeof(T) == 8, std::int64_t, std::int32_t>;
  using I = xsimd::batch<index_type, A>;
  static_assert(I::size == B::size);
  alignas(64) index_type fi[B::size], si[B::size];
  for (std::size_t k = 0; k < B::size; ++k) fi[k] = first[k], si[k] = second[k];
  const I ii = I::load_aligned(fi), jj = I::load_aligned(si);
  auto g3 = [](const T* const (&c)[3], const I& idx) {
    return Vec3<B>{B::gather(c[0], idx), B::gather(c[1], idx), B::gather(c[2], idx)};
  };
  if constexpr (Need::velocity) l.dv = g3(a.velocity, ii) - g3(a.velocity, jj);
  if constexpr (Need::tangential) l.wi = g3(a.angular_velocity, ii), l.wj = g3(a.angular_velocity, jj);
}

/// Pass 1b's motion part: velocity differences and spins of the listed contacts by scalar loads
/// (unless pass 2 gathers them by hardware).
template <class Need, bool Hardware, class Access, class Buf>
PEENDEM_PAIR_INLINE void fill_motion_lanes(const Access& particles, Buf& buf, std::size_t listed) {
  if constexpr (Hardware || !(Need::velocity || Need::tangential)) return;
  else
    for (std::size_t l = 0; l < listed; ++l) {
      opaque(l);
      const std::uint32_t i = buf.first[l], j = buf.second[l];
      if constexpr (Need::velocity) {
        const Vec3<typename Access::scalar_type> dv = particles.velocity(i) - particles.velocity(j);
        buf.dv[0][l] = dv.x, buf.dv[1][l] = dv.y, buf.dv[2][l] = dv.z;
      }
      if constexpr (Need::tangential) {
        const auto wi = particles.angular_velocity(i), wj = particles.angular_velocity(j);
        buf.wi[0][l] = wi.x, buf.wi[1][l] = wi.y, buf.wi[2][l] = wi.z;
        buf.wj[0][l] = wj.x, buf.wj[1][l] = wj.y, buf.wj[2][l] = wj.z;
      }
    }
}

/// The loop, in chunks of candidate pairs, each in passes (the scalar passes are shared by both
/// paths, so scalar and batch list exactly the same contacts):
///  1. the contact test of every candidate (positions and radii only, scalar) into a byte per
///     candidate, then the positions of the contacts listed without branches (the index is
///     always written, the count advances by the byte). Keeping the test's latency out of the
///     listing loop's store addresses was measured 5-10 % faster than listing in the test loop;
///  1b. for the listed pairs only, scalar loads of the relative position and velocity, radii,
///     spins and history into the chunk's lane buffers, padded to a whole block by lanes with
///     zero radius at zero distance (no contact, finite); the chunk's history is then zeroed,
///     which resets the candidates not in contact;
///  2. the law on the listed pairs, W at a time from aligned loads, every lane a contact,
///     handing each block's results to `emit(first, second, pair, count, out)` in block order
///     (pair = positions in the candidate list; not filled by the AVX-512 listing when
///     pair_index is false), with a tangential law tangential_emit_group blocks at a time; the
///     contacts' history written back after the chunk.
/// Up to this many particles the AVX-512 loop keeps velocities, spins and force sums in
/// per-particle rows (detail/avx512_passes.hpp); beyond, the rows outgrow the caches and the
/// extra passes over them cost more than they save (measured at 1e6 particles).
inline constexpr std::size_t packed_rows_limit = std::size_t(1) << 17;

/// One past the largest particle index in the list (0 for an empty list).
inline std::size_t index_bound(const PairList& pairs) noexcept {
  std::uint32_t top = 0;
  for (std::size_t k = 0; k < pairs.size; ++k)
    top = std::max(top, std::max(pairs.first_at(k), pairs.second_at(k)));
  return pairs.size > 0 ? std::size_t(top) + 1 : 0;
}

/// An upper bound of the particle indices in the list: the access's particle count when it
/// has one (HasParticleCount), else one past the largest index found in the list.
template <class Access>
std::size_t particle_bound(const Access& particles, const PairList& pairs) noexcept {
  if constexpr (HasParticleCount<Access>)
    return pairs.size > 0 ? std::size_t(particles.size()) : 0;
  else
    return index_bound(pairs);
}

template <class Lanes, class Law, class T, class Access, class H, class Emit>
void pair_loop(const Law& law, const ContactCoefficients<T>& coefficients, const Access& particles,
               const PairList& pairs, H* history, T dt, Emit&& emit,
               [[maybe_unused]] std::size_t bound = 0,  // (read by the AVX-512 listing only)
               bool pair_index = true) {
  using S = typename lane_type<Lanes, T>::type;
  constexpr std::size_t W = lane_io<S>::width;
  constexpr gather_mode Gather = Lanes::gather;
  using need = typename law_needs<Law>::type;
  using slots = HistorySlots<typename Law::tangential_law>;
  constexpr int HS = Law::needs_history ? slots::count : 0;
  static_assert(lane_pad >= W);
  constexpr bool hardware = W > 1 && Gather == gather_mode::hardware && HasSoaArrays<Access>;
  const ContactCoefficients<S> c = broadcast<S>(coefficients);
  const S dt_lanes(dt);
  constexpr std::size_t group = W > 1 && need::tangential ? tangential_emit_group : 1;
  BlockOutput<T, W> outs[group];  // the results of the blocks not yet emitted
  if constexpr (!law_needs<Law>::tangential)
    for (int q = 0; q < 3; ++q)
      for (std::size_t l = 0; l < W; ++l) outs[0].torque_i[q][l] = outs[0].torque_j[q][l] = T(0);
  ChunkLanes<T, need, HS> buf;
  alignas(64) std::uint32_t sel[pair_chunk];
  alignas(64) std::uint8_t touching[pair_chunk];

  // Pass 1 (and 1b's geometry and history) as one AVX-512 pass where it applies.
  constexpr bool vectorised = vector_listing<Lanes, T, Access>;
  [[maybe_unused]] const bool listing = vectorised && pairs.stride == 1;
  [[maybe_unused]] const T* packed = nullptr;
  [[maybe_unused]] const T* packed_motion = nullptr;  // (double: velocities and spins in rows)
#if PEENDEM_AVX512_LISTING
  if constexpr (vectorised && std::is_same_v<T, double>)
    if (listing && pairs.size > 0) {
      const SoaArrays<T> a = particles.soa();
      const std::size_t n = bound > 0 ? bound : particle_bound(particles, pairs);
      packed = pack_xyzr(a.position, a.radius, n);
      if (n <= packed_rows_limit) {
        if constexpr (need::tangential)
          packed_motion = pack_motion<true>(a.velocity, a.angular_velocity, n);
        else if constexpr (need::velocity)
          packed_motion = pack_motion<false>(a.velocity, a.angular_velocity, n);
      }
    }
#endif
  T* history_slot[HS > 0 ? HS : 1] = {};
  if constexpr (HS > 0)
    for (int q = 0; q < HS; ++q) history_slot[q] = history->slot(q);

  for (std::size_t k0 = 0; k0 < pairs.size; k0 += pair_chunk) {
    const std::size_t m = pairs.size - k0 < pair_chunk ? pairs.size - k0 : pair_chunk;
    std::size_t listed = 0;
#if PEENDEM_AVX512_LISTING
    if constexpr (vectorised) {
      if (listing) {
        const SoaArrays<T> a = particles.soa();
        if constexpr (std::is_same_v<T, double>) {  // motion from the rows in pass 2, if any
          listed = list_contacts_packed<HS>(packed, pairs.first, pairs.second, k0, m, buf,
                                            history_slot, pair_index);
          if (!packed_motion) fill_motion_lanes<need, hardware>(particles, buf, listed);
        } else {
          listed = list_contacts_avx512<HS>(a.position, a.radius, pairs.first, pairs.second, k0,
                                            m, buf, history_slot, pair_index);
          fill_motion_lanes<need, hardware>(particles, buf, listed);
        }
      }
    }
#endif
    if (!listing) {
      // Pass 1: contact test, then the branch-free list of the contacts.
      for (std::size_t l = 0; l < m; ++l) {
        opaque(l);
        const std::size_t i = pairs.first_at(k0 + l), j = pairs.second_at(k0 + l);
        const T measure =
            pair_contact_measure(particles.position(i) - particles.position(j),
                                 T(particles.radius(i)), T(particles.radius(j)));
        touching[l] = measure > T(0);
      }
      for (std::size_t l = 0; l < m; ++l) {
        sel[listed] = std::uint32_t(l);
        listed += touching[l];
      }
      // Pass 1b: lane buffers of the listed contacts.
      for (std::size_t l = 0; l < listed; ++l) {
        opaque(l);
        const std::size_t k = k0 + sel[l];
        const std::uint32_t i = pairs.first_at(k), j = pairs.second_at(k);
        buf.first[l] = i, buf.second[l] = j, buf.pair[l] = std::uint32_t(k);
        const Vec3<T> d = particles.position(i) - particles.position(j);
        buf.d[0][l] = d.x, buf.d[1][l] = d.y, buf.d[2][l] = d.z;
        buf.ri[l] = particles.radius(i), buf.rj[l] = particles.radius(j);
        for (int q = 0; q < HS; ++q) buf.history[q][l] = history_slot[q][k];
      }
      fill_motion_lanes<need, hardware>(particles, buf, listed);
    }
    // The chunk's history is reset (contiguous stores); pass 2 writes the contacts' back.
    if (!listing)  // (the vector listing's write-back resets the candidates not in contact)
      for (int q = 0; q < HS; ++q) std::fill_n(history->slot(q) + k0, m, T(0));
    const std::size_t padded = (listed + W - 1) / W * W;
    for (std::size_t l = listed; l < padded; ++l) {
      buf.first[l] = buf.first[0], buf.second[l] = buf.second[0];
      if (pair_index || !listing) buf.pair[l] = buf.pair[0];
      for (int q = 0; q < 3; ++q) {
        buf.d[q][l] = T(0);
        if constexpr (need::velocity) buf.dv[q][l] = T(0);
        if constexpr (need::tangential) buf.wi[q][l] = buf.wj[q][l] = T(0);
      }
      buf.ri[l] = buf.rj[l] = T(0);
      for (int q = 0; q < HS; ++q) buf.history[q][l] = T(0);
    }
    // Pass 2: the law, W listed contacts at a time.
    for (std::size_t b = 0; b < padded; b += W) {
      BlockOutput<T, W>& out = outs[b / W % group];
      auto lanes = load_relative<S, need>(buf, b);
      if constexpr (hardware)
        gather_motion<S, need>(particles.soa(), buf.first + b, buf.second + b, lanes);
#if PEENDEM_AVX512_LISTING
      if constexpr (vectorised && std::is_same_v<T, double> && (need::velocity || need::tangential))
        if (packed_motion) {
          __m512d vi[3], wi[3], vj[3], wj[3];
          load_motion8<need::tangential>(packed_motion, buf.first + b, vi, wi);
          load_motion8<need::tangential>(packed_motion, buf.second + b, vj, wj);
          lanes.dv = {S(vi[0]) - S(vj[0]), S(vi[1]) - S(vj[1]), S(vi[2]) - S(vj[2])};
          if constexpr (need::tangential)
            lanes.wi = {S(wi[0]), S(wi[1]), S(wi[2])}, lanes.wj = {S(wj[0]), S(wj[1]), S(wj[2])};
        }
#endif
      typename Law::template History<S> h{};
      if constexpr (HS > 0) {
        S s[HS];
        for (int q = 0; q < HS; ++q) s[q] = lane_io<S>::load(buf.history[q] + b);
        h = slots::from_slots(static_cast<const S*>(s));
      }
      pair_block<S>(law, c, lanes, h, dt_lanes, out);
      if constexpr (HS > 0) {
        S s[HS];
        slots::to_slots(h, s);
        for (int q = 0; q < HS; ++q) lane_io<S>::store(buf.history[q] + b, s[q]);
      }
      if (b / W % group == group - 1 || b + W == padded)  // the group's last block: emit it all
        for (std::size_t e = b / W / group * group * W; e <= b; e += W)
          emit(buf.first + e, buf.second + e, buf.pair + e, listed - e < W ? listed - e : W,
               outs[e / W % group]);
    }
#if PEENDEM_AVX512_LISTING
    if constexpr (vectorised && HS > 0)
      if (listing) {
        write_back_history<HS>(buf, k0, m, history_slot);
        continue;
      }
#endif
    for (int q = 0; q < HS; ++q) {
      T* dst = history->slot(q);
      for (std::size_t l = 0; l < listed; ++l) dst[buf.pair[l]] = buf.history[q][l];
    }
  }
}

/// Adds pair results to the particles in pair order. A run of consecutive pairs with the same
/// first particle is summed in registers and added to it once: on an i-major list this breaks
/// the chain of read-modify-writes on one particle (each waiting for the store before), the
/// bottleneck of a naive scatter. The sums are the same whatever the lane width.
template <class Access>
struct RunAccumulator {
  using T = typename Access::scalar_type;
  Access& p;
  std::size_t current = std::size_t(-1);
  Vec3<T> force{T(0), T(0), T(0)}, torque{T(0), T(0), T(0)};
  bool torques = false;

  PEENDEM_PAIR_INLINE void flush() {
    if (current == std::size_t(-1)) return;
    p.add_force(current, force);
    if (torques) p.add_torque(current, torque);
    current = std::size_t(-1);
  }
  PEENDEM_PAIR_INLINE void add(std::size_t i, std::size_t j, const Vec3<T>& f) {
    if (i != current) {
      flush();
      current = i, force = f;
    } else {
      force = force + f;
    }
    p.add_force(j, -f);
  }
  PEENDEM_PAIR_INLINE void add(std::size_t i, std::size_t j, const Vec3<T>& f, const Vec3<T>& ti,
                               const Vec3<T>& tj) {
    torques = true;
    if (i != current) {
      flush();
      current = i, force = f, torque = ti;
    } else {
      force = force + f, torque = torque + ti;
    }
    p.add_force(j, -f);
    p.add_torque(j, tj);
  }
};

/// Adds each pair's results to both particles directly, in pair order (no branch). On a list of
/// contacts only, the runs of one first particle are short (about 3 in a dense packing), so
/// the chains of read-modify-writes on it are short and overlap; a run-summing branch there
/// mispredicts at most run ends (RunAccumulator, kept for accumulate_pair_forces' zero pairs).
template <class Access>
struct DirectAccumulator {
  using T = typename Access::scalar_type;
  Access& p;
  PEENDEM_PAIR_INLINE void flush() {}
  PEENDEM_PAIR_INLINE void add(std::size_t i, std::size_t j, const Vec3<T>& f) {
    p.add_force(i, f);
    p.add_force(j, -f);
  }
  PEENDEM_PAIR_INLINE void add(std::size_t i, std::size_t j, const Vec3<T>& f, const Vec3<T>& ti,
                               const Vec3<T>& tj) {
    p.add_force(i, f);
    p.add_torque(i, ti);
    p.add_force(j, -f);
    p.add_torque(j, tj);
  }
};

template <class T, class Law>
void check_history(const PairHistory<T, typename Law::tangential_law>& history, std::size_t pairs) {
  if (history.size() != pairs)
    throw invalid_argument("history", "history size = " + std::to_string(history.size()) +
                                          " must equal the number of pairs " +
                                          std::to_string(pairs));
}

template <class Access>
  requires ParticleAccess<std::remove_cvref_t<Access>>
auto& access_of(Access& a) {
  return a;
}
template <class T>
StoreAccess<T> access_of(ParticleStore<T>& s) {
  return StoreAccess<T>(s);
}

}  // namespace detail

/// Type of the per-pair history a law needs.
template <class Law, class T>
using pair_history_t = PairHistory<T, typename Law::tangential_law>;

/// Adds every pair's contact force and torque to the particles (a ParticleAccess or a
/// ParticleStore). The law must need history (MindlinTangential): `history` holds one entry per
/// pair, read and written. Lanes: simd_lanes<Arch> (default) or scalar_lanes.
template <class Lanes = simd_lanes<>, class Law, class T, class Particles>
void add_pair_forces(const Law& law, const ContactCoefficients<T>& coefficients,
                     Particles&& particles, const PairList& pairs,
                     pair_history_t<Law, T>& history, T dt) {
  detail::check_history<T, Law>(history, pairs.size);
  auto&& p = detail::access_of(particles);
  static_assert(std::is_same_v<typename std::remove_cvref_t<decltype(p)>::scalar_type, T>,
                "the particles' scalar_type must be the coefficients' T");
  using Access = std::remove_cvref_t<decltype(p)>;
  constexpr bool tangential = detail::law_needs<Law>::tangential;
  std::size_t bound = 0;  // particles the list reaches (0: not needed)
#if PEENDEM_AVX512_LISTING
  // The AVX-512 loop over unit-stride arrays sums per particle in rows (PackedAccumulator).
  if constexpr (detail::vector_listing<Lanes, T, Access> && std::is_same_v<T, double>)
    bound = detail::particle_bound(p, pairs);
  if constexpr (detail::vector_listing<Lanes, T, Access> && std::is_same_v<T, double> &&
                HasSoaOutputs<Access>)
    if (pairs.stride == 1 && bound <= detail::packed_rows_limit) {
      detail::PackedAccumulator rows(bound);
      detail::pair_loop<Lanes>(
          law, coefficients, p, pairs, &history, dt,
          [&](const std::uint32_t* first, const std::uint32_t* second, const std::uint32_t*,
              std::size_t count, const auto& out) {
            rows.add<tangential>(first, second, count, out);
          },
          bound, false);
      const SoaOutputs<T> o = p.soa_outputs();
      rows.flush<tangential>(o.force, o.torque);
      return;
    }
#endif
  detail::DirectAccumulator<Access> acc{p};
  detail::pair_loop<Lanes>(law, coefficients, p, pairs, &history, dt,
                           [&](const std::uint32_t* first, const std::uint32_t* second,
                               const std::uint32_t*, std::size_t count, const auto& out) {
                             for (std::size_t l = 0; l < count; ++l) {
                               const Vec3<T> f{out.force[0][l], out.force[1][l], out.force[2][l]};
                               if constexpr (tangential)
                                 acc.add(first[l], second[l], f,
                                         {out.torque_i[0][l], out.torque_i[1][l], out.torque_i[2][l]},
                                         {out.torque_j[0][l], out.torque_j[1][l], out.torque_j[2][l]});
                               else
                                 acc.add(first[l], second[l], f);
                             }
                           }, bound, false);
  acc.flush();
}

/// The same for laws without per-pair history (no tangential law, or one without memory).
template <class Lanes = simd_lanes<>, class Law, class T, class Particles>
  requires(!Law::needs_history)
void add_pair_forces(const Law& law, const ContactCoefficients<T>& coefficients,
                     Particles&& particles, const PairList& pairs, T dt = T(0)) {
  pair_history_t<Law, T> none(pairs.size);
  add_pair_forces<Lanes>(law, coefficients, particles, pairs, none, dt);
}

/// Per-pair results only (no accumulation), for hosts that accumulate themselves or observe
/// pair forces; `out` is resized to the pair count. History as in add_pair_forces.
template <class Lanes = simd_lanes<>, class Law, class T, class Particles>
void compute_pair_forces(const Law& law, const ContactCoefficients<T>& coefficients,
                         Particles&& particles, const PairList& pairs,
                         pair_history_t<Law, T>& history, T dt, PairForces<T>& out) {
  detail::check_history<T, Law>(history, pairs.size);
  auto&& p = detail::access_of(particles);
  out.resize(pairs.size);  // pairs not in contact keep zero
  detail::pair_loop<Lanes>(law, coefficients, p, pairs, &history, dt,
                           [&](const std::uint32_t*, const std::uint32_t*,
                               const std::uint32_t* pair, std::size_t count, const auto& block) {
                             for (int c = 0; c < 3; ++c)
                               for (std::size_t l = 0; l < count; ++l) {
                                 out.force[c][pair[l]] = block.force[c][l];
                                 out.torque_first[c][pair[l]] = block.torque_i[c][l];
                                 out.torque_second[c][pair[l]] = block.torque_j[c][l];
                               }
                           });
}

/// Adds per-pair results to the particles in pair order (deterministic, conflict-free).
template <class T, class Particles>
void accumulate_pair_forces(const PairList& pairs, const PairForces<T>& forces,
                            Particles&& particles, bool with_torques = true) {
  auto&& p = detail::access_of(particles);
  detail::RunAccumulator<std::remove_cvref_t<decltype(p)>> acc{p};
  for (std::size_t k = 0; k < pairs.size; ++k) {
    const Vec3<T> f{forces.force[0][k], forces.force[1][k], forces.force[2][k]};
    if (with_torques)
      acc.add(pairs.first_at(k), pairs.second_at(k), f,
              {forces.torque_first[0][k], forces.torque_first[1][k], forces.torque_first[2][k]},
              {forces.torque_second[0][k], forces.torque_second[1][k], forces.torque_second[2][k]});
    else
      acc.add(pairs.first_at(k), pairs.second_at(k), f);
  }
  acc.flush();
}

}  // namespace peendem

#undef PEENDEM_PAIR_INLINE

PEENDEM_INTRINSIC_WARNINGS_ON
