// peendem/scene/simulation.hpp: the shot-peening scene assembled from policies at compile time:
// a contact law, a shot-target restitution model, a pair source for shot-shot contacts, an
// emitter and any number of observers. SI units (s, m, m/s, kg, N, J); angles in degrees.
//
// Target. A rigid wall from geometry/walls.hpp chosen at run time: a Plane (default: z = 0,
// normal +z), a Rectangle, or a Box (the paper's 30 mm cube, with its edges and sides); one
// std::visit per step picks the loop, so the choice costs nothing per particle. Impact points
// are mapped to 2-D by `spot_coordinates` (default: x, y of the plane z = 0) for the spot
// counter, which suits impacts on one face. Shots whose centre leaves the domain box are
// removed.
//
// Time step: velocity Verlet, kick-drift-kick at a fixed dt, as integrate/binary_impact.hpp:
//   kick dt/2 (forces of the last evaluation) -> drift dt -> emit -> remove shots outside the
//   domain -> update pairs -> evaluate forces with the half-step velocities -> end finished
//   contact episodes (observers) -> kick dt/2.
// Emitted shots enter at the end of the drift, advanced ballistically by the emitter.
// Without gravity only the shots a contact pushed are kicked, and at a fixed step only the
// shots that could be near the target (a mesh: the Box that holds it) or the domain's bounds
// are tested (quiet shots, list_near_wall); the guards then check only those and the pushed ones
// (shots_to_check()). Both give what a pass over every shot gives, to the bit. The pair list
// then also gets a bound on each step's travel (update_pairs), so it measures the shots' moves
// about once per rebuild rather than at every step, with the same rebuilds.
//
// Contact episodes. Shot-target contacts are keyed by the shot's stable id, shot-shot contacts
// by the id pair, so swap-removal does not disturb them. At the first step in contact the
// coefficients are fixed: the shot-target CoR comes from the restitution model with the
// ImpactInfo of that step (speed, angle, and the spot count from a SpotCounter, which exists
// only if the model needs_spot_count); shot-shot contacts use `shot_shot_restitution`. The
// tangential spring is stored only if the law needs_history; the shot-shot contact map exists
// only if the pair source needs_pairs (static checks in tests/scene/test_simulation.cpp).
//
// Energy book-keeping. A kick of length h changes a body's kinetic energy by exactly
//   1/2 m |v + h F/m|^2 - 1/2 m |v|^2 = h F . v_bar,   v_bar = v + h F/(2m)
// (likewise h tau . w_bar for rotation), which is linear in F for the fixed v_bar of that kick,
// so the change splits exactly into one share per contact and one for gravity. Each episode
// sums its shares (its `energy_loss` is minus the sum); the ledger sums all of them with the
// kinetic energy of emitted and removed shots, so that
//   KE(now) = emitted - removed + gravity work + shot-target work + shot-shot work
// holds to rounding. What is booked is the kinetic energy each contact removed over its
// episode: damping and friction, plus the explicit scheme's non-conservation of the elastic
// part (small at the paper's ~13 steps per contact, not zero).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <iterator>
#include <limits>
#include <numbers>
#include <span>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>
#include <xsimd/xsimd.hpp>

#include "peendem/contact/contact_law.hpp"
#include "peendem/core/detail/batch_scan.hpp"
#include "peendem/core/detail/flat_map.hpp"
#include "peendem/core/effective.hpp"
#include "peendem/core/error.hpp"
#include "peendem/core/lanes.hpp"
#include "peendem/core/material.hpp"
#include "peendem/core/particles.hpp"
#include "peendem/core/threads.hpp"
#include "peendem/emit/emitter.hpp"
#include "peendem/geometry/mesh.hpp"
#include "peendem/geometry/walls.hpp"
#include "peendem/integrate/binary_impact.hpp"
#include "peendem/integrate/multi_rate.hpp"
#include "peendem/observe/events.hpp"
#include "peendem/restitution/impact_info.hpp"
#include "peendem/restitution/spot_counter.hpp"

namespace peendem {

/// The walls a scene's target can be: an analytic wall, or a triangle mesh (a real part, read
/// from STL by geometry/stl.hpp) whose contacts (faces, edges, vertices, several at once in a
/// concave corner) are sampled by dt: resolved contacts need a wall that reports its gap.
template <class T = double>
using TargetGeometry = std::variant<Plane<T>, Rectangle<T>, Box<T>, MeshTarget<T>>;

template <class T = double>
struct SceneSettings {
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  static constexpr T infinity = std::numeric_limits<T>::infinity();

  T time_step = std::numeric_limits<T>::quiet_NaN();  ///< dt (s), must be set
  Material<T> shot_material = Material<T>::steel();
  Material<T> target_material = Material<T>::steel();
  TargetGeometry<T> target = Plane<T>(Vector3::Zero(), Vector3::UnitZ());
  TargetPlaneCoordinates<T> spot_coordinates{};  ///< impact point -> 2-D, for spot counting
  T shot_target_friction = T(0);          ///< Coulomb mu, shot-target
  T shot_shot_friction = T(0);            ///< Coulomb mu, shot-shot
  T shot_shot_restitution = T(0.5);       ///< normal and tangential CoR, shot-shot (paper: 0.5)
  Vector3 gravity = Vector3::Zero();      ///< m/s^2
  Vector3 domain_lower = Vector3::Constant(-infinity);  ///< shots with centre outside are removed
  Vector3 domain_upper = Vector3::Constant(infinity);
  T influence_radius = T(0.58e-3);        ///< spot counter's region of influence (m)
  /// Spot counts (TargetImpact::spot_count) for the impact records also where the restitution
  /// model reads none: matters only for a model whose run-time reads_spot_count() can say it
  /// does not (a model chosen at run time, as in the examples); false then leaves them 0 and
  /// saves the count, ~2 % of a fixed-CoR run of the paper's scene.
  bool record_spot_counts = true;
  std::size_t shot_limit = std::numeric_limits<std::size_t>::max();  ///< shots beyond are dropped
  /// Resolved shot-target contacts: a shot that will touch a face of the target within the
  /// next step, with no other shot in reach for the contact's duration, has its whole contact
  /// integrated from the exact touch with at least this many steps per elastic contact
  /// duration (integrate/binary_impact.hpp, ResolvedContact), so the delivered CoR is the
  /// prescribed one at any dt. The scene then holds the shot on that trajectory at its own
  /// step boundaries. 0: every contact is sampled by dt (as EDEM and LIGGGHTS do).
  int resolved_steps_per_contact = 64;
  /// Multi-rate stepping (integrate/multi_rate.hpp): shots that cannot touch anything within a
  /// macro step of substeps * time_step fly it in one exact ballistic step; the others take
  /// the fine steps. Off (substeps = 0) by default.
  MultiRate<T> multi_rate{};
  /// Threads for the passes over shot-shot contacts and over all shots (core/threads.hpp):
  /// 1 .. 1024, above 1 only in a build with OpenMP. Results are bit-identical for any count;
  /// only scenes with thousands of contacts or shots gain (benchmarks/scaling).
  int threads = 1;
};

/// Kinetic-energy ledger of the scene (J); see the header comment.
template <class T = double>
struct EnergyLedger {
  T emitted = T(0);           ///< kinetic energy of shots when they entered
  T removed = T(0);           ///< kinetic energy of shots when they left the domain
  T gravity_work = T(0);
  T shot_target_work = T(0);  ///< kinetic-energy change by shot-target contacts (<= 0 lost)
  T shot_shot_work = T(0);
  /// What the balance says the kinetic energy is now.
  [[nodiscard]] T expected_kinetic_energy() const noexcept {
    return emitted - removed + gravity_work + shot_target_work + shot_shot_work;
  }
};

/// When run() stops (any one that holds).
template <class T = double>
struct StopConditions {
  T simulated_time = std::numeric_limits<T>::infinity();  ///< stop at time >= this (s)
  std::size_t shots_emitted = std::numeric_limits<std::size_t>::max();  ///< stop once emitted
  /// Stop once this many shot-target contact episodes have ended.
  std::size_t target_impacts = std::numeric_limits<std::size_t>::max();
  /// Stop once the shot limit (SceneSettings::shot_limit) is reached and no shot is left.
  bool drained = true;
  std::uint64_t steps = std::numeric_limits<std::uint64_t>::max();  ///< steps of this run
};

enum class StopReason { simulated_time, shots_emitted, target_impacts, drained, steps, callback };

namespace detail {
struct NoStepCallback {
  template <class Sim>
  void operator()(const Sim&) const noexcept {}
};
template <int Tag>
struct Empty {};  // distinct tags, so several absent members share no address

/// State of one contact episode; `Extra` carries what the event needs from its start.
template <class T, class Law, class Extra>
struct ContactEpisode {
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  ContactCoefficients<T> coefficients{};
  [[no_unique_address]] typename Law::template History<T> history{};
  T peak_normal_force = T(0);
  T work = T(0);  ///< kinetic-energy change this contact caused so far (J)
  std::uint64_t last_step = 0;  ///< step of the last evaluation that found overlap
  std::uint32_t steps_in_contact = 0;
  std::uint32_t index_i = 0, index_j = 0;  ///< particle indices at the last evaluation
  std::uint64_t id_i = 0, id_j = 0;        ///< and the particles' ids
  Vector3 force_i = Vector3::Zero();       ///< on i (j receives minus it), last evaluation
  Vector3 torque_i = Vector3::Zero(), torque_j = Vector3::Zero();
  Extra extra{};
};

struct PairIdKey {
  std::uint64_t lo = 0, hi = 0;
  friend bool operator==(const PairIdKey&, const PairIdKey&) = default;
  friend bool operator<(const PairIdKey& a, const PairIdKey& b) {
    return a.lo != b.lo ? a.lo < b.lo : a.hi < b.hi;
  }
};
struct PairIdKeyHash {
  static std::uint64_t mix(std::uint64_t z) noexcept {  // splitmix64 finaliser
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  std::size_t operator()(const PairIdKey& k) const noexcept {
    return static_cast<std::size_t>(mix(k.lo ^ mix(k.hi + 0x9e3779b97f4a7c15ULL)));
  }
};
}  // namespace detail

/// The scene's pair-source interface (spatial/pairs.hpp states the full PairSource concept).
template <class P, class T>
concept ScenePairSource = requires(P& source, const P& const_source, const ParticleStore<T>& store,
                                   std::size_t k) {
  { P::needs_pairs } -> std::convertible_to<bool>;
  source.update(store);
  { const_source.pairs().size() } -> std::convertible_to<std::size_t>;
  { const_source.pairs().first(k) } -> std::convertible_to<std::uint32_t>;
  { const_source.pairs().second(k) } -> std::convertible_to<std::uint32_t>;
};

template <class T, class Law, class Restitution, class Pairs, class EmitterT, class... Observers>
  requires RestitutionModel<Restitution, T> && ScenePairSource<Pairs, T> && Emitter<EmitterT> &&
           std::is_same_v<typename EmitterT::scalar_type, T>
class Simulation {
public:
  using scalar_type = T;
  using Vector3 = Eigen::Matrix<T, 3, 1>;
  using id_type = typename ParticleStore<T>::id_type;
  static constexpr bool has_shot_shot = Pairs::needs_pairs;
  static constexpr bool counts_spots = Restitution::needs_spot_count;
  /// Whether the pair source takes a bound on the shots' travel per update (HashedCellList).
  static constexpr bool pairs_take_travel =
      requires(Pairs& p, const ParticleStore<T>& s) { p.update(s, T(0)); };
  /// Whether it also measures the moves in a frame of its own (HashedCellList: the elapsed
  /// time per update, and frame_velocity()); the travel bound is then relative to that frame.
  static constexpr bool pairs_take_frame =
      pairs_take_travel && requires(Pairs& p, const ParticleStore<T>& s) {
        p.update(s, T(0), T(0));
        { p.frame_velocity()[2] } -> std::convertible_to<T>;
      };
  /// Whether it searches its candidates for contacts over a range of them, with revisits
  /// (HashedCellList::for_each_possible_contact_in): the search can then split over threads.
  static constexpr bool pairs_search_ranges =
      requires(Pairs& p, const ParticleStore<T>& s, bool (*visit)(std::size_t)) {
        p.begin_possible_contacts();
        p.for_each_possible_contact_in(s, std::size_t(0), std::size_t(0), visit);
      };

  /// What an episode keeps of its start. `kinetic_energy`: its shots' kinetic energy when it
  /// began (J), before any of its force: with the other episodes it is linked with, a bound on
  /// the energy it can give a shot (multi-rate stepping's speed cap).
  struct TargetStart {
    TargetImpact<T> impact;
    T kinetic_energy = T(0);
  };
  struct PairStart {
    T time = T(0);
    T normal_speed = T(0);
    T kinetic_energy = T(0);
  };
  using TargetEpisode = detail::ContactEpisode<T, Law, TargetStart>;
  using PairEpisode = detail::ContactEpisode<T, Law, PairStart>;
  /// Shot-target episodes keyed by {shot id, feature}: feature 0 for an analytic wall (one
  /// contact per shot, continuing over its edges), the mesh's feature id for a mesh target.
  using TargetKey = detail::PairIdKey;
  using target_contact_storage =
      detail::FlatMap<TargetKey, TargetEpisode, detail::PairIdKeyHash>;
  /// Empty when the pair source finds no pairs.
  using pair_contact_storage =
      std::conditional_t<has_shot_shot,
                         detail::FlatMap<detail::PairIdKey, PairEpisode, detail::PairIdKeyHash>,
                         detail::Empty<0>>;
  /// Empty when the restitution model does not read the spot count.
  using spot_storage = std::conditional_t<counts_spots, SpotCounter<T>, detail::Empty<1>>;
  using observer_storage = std::tuple<Observers...>;

  /// Throws peendem::invalid_argument naming the setting that is out of range.
  Simulation(const SceneSettings<T>& settings, Law law, Restitution restitution, Pairs pairs,
             EmitterT emitter, Observers... observers)
      : settings_(settings),
        law_(std::move(law)),
        restitution_(std::move(restitution)),
        pairs_(std::move(pairs)),
        emitter_(std::move(emitter)),
        observers_(std::move(observers)...) {
    require_positive("time_step", settings.time_step);
    require_non_negative("shot_target_friction", settings.shot_target_friction);
    require_non_negative("shot_shot_friction", settings.shot_shot_friction);
    require_restitution("shot_shot_restitution", settings.shot_shot_restitution);
    if (settings.resolved_steps_per_contact != 0)  // 0 = off
      require_in("resolved_steps_per_contact", settings.resolved_steps_per_contact, 8,
                 bound::closed, 100000, bound::closed);
    for (int c = 0; c < 3; ++c) {
      require_finite("gravity", settings.gravity[c]);
      if (!(settings.domain_lower[c] < settings.domain_upper[c]))
        throw invalid_argument("domain", "domain_lower[" + std::to_string(c) + "] = " +
                                             detail::format_value(settings.domain_lower[c]) +
                                             " must be below domain_upper = " +
                                             detail::format_value(settings.domain_upper[c]));
    }
    settings.multi_rate.validate();
    require_threads("threads", settings.threads);
    if constexpr (counts_spots) spots_ = SpotCounter<T>(settings.influence_radius);
    if (const auto* mesh = std::get_if<MeshTarget<T>>(&settings_.target))
      mesh_box_ = enclosing_box(mesh->mesh());
    has_gravity_ = settings.gravity.squaredNorm() > T(0);
    if constexpr (pairs_take_travel) {
      T scale = T(0);
      for (int a = 0; a < 3; ++a)
        scale = std::max({scale, std::abs(settings.domain_lower[a]),
                          std::abs(settings.domain_upper[a])});
      travel_.drift_rounding = T(16) * std::numeric_limits<T>::epsilon() * scale;
    }
  }

  /// Advances the scene by one step: dt, or with multi-rate stepping one macro step of
  /// multi_rate.substeps fine steps.
  void step() {
    if (settings_.multi_rate.enabled()) macro_step();
    else fine_step(true);
  }

  /// With threads, a pass splits only where each thread gets at least this many shots,
  /// contacts or episodes (min_per_thread), or candidate pairs to search: below that, on a
  /// 2-core Zen 5 VM, moving the data between the cores' caches cost more than the second
  /// thread saved (a 1e4-shot bed ran 7 % slower split; benchmarks/scaling, README).
  static constexpr std::size_t min_per_thread = 16384, min_candidates_per_thread = 65536;

private:
  /// One step dt of the shots in the particle store (all shots, unless multi-rate stepping
  /// keeps the free ones in the ballistic store).
  void fine_step(bool emit_now) {
    const T dt = settings_.time_step;
    kick<true>(dt / 2);  // and drift(dt), in the same pass
    ++steps_;
    time_ = start_time_ + T(steps_) * dt;  // no drift of the clock over long runs
    follow_resolved_contacts();
    if (emit_now) take_emitted(time_);
    enter_pending();
    find_due();
    if (remove_outside(store_, quiet_ready())) find_due();  // indices moved
    update_pairs();
    evaluate_forces();
    end_episodes();
    kick(dt / 2);
    if (settings_.resolved_steps_per_contact > 0)
      std::visit([&](const auto& wall) { resolve_new_target_contacts(wall); }, settings_.target);
    list_checked_shots();
    particle_steps_ += store_.size();
    fine_particle_steps_ += store_.size();
    std::apply([&](auto&... o) { (notify_step(o), ...); }, observers_);
  }

public:

  /// Steps until a stop condition holds; `callback(const Simulation&)` runs after each step
  /// and may return false to stop.
  ///
  /// Observers with `on_step(const Simulation&)` are called after every step (run-time guards
  /// live there, observe/stability_guard.hpp); when a step or a callback throws, observers with
  /// `flush()` are flushed before the exception leaves run(), so what was recorded is kept.
  template <class Callback = detail::NoStepCallback>
  StopReason run(const StopConditions<T>& stop, Callback&& callback = {}) {
    try {
      return run_steps(stop, callback);
    } catch (...) {
      flush_observers();
      throw;
    }
  }

  /// Writes or reads (Archive::reading) the scene's whole state between two steps: use
  /// io/checkpoint.hpp's save_checkpoint / load_checkpoint. Every observer, the emitter and
  /// the spot counter take part; the pair source is rebuilt at the next step.
  template <class Archive>
  void checkpoint(Archive& a) {
    a(store_);
    a(ballistic_);
    a(pending_);
    a(target_);
    a(resolved_);
    if constexpr (has_shot_shot) a(shot_);
    if constexpr (counts_spots) a(spots_);
    a(emitter_);
    std::apply([&](auto&... o) { (a(o), ...); }, observers_);
    a(energy_);
    a(deepest_);
    a(start_time_);
    a(time_);
    a(steps_);
    a(particle_steps_);
    a(fine_particle_steps_);
    a(shots_emitted_);
    a(shots_removed_);
    a(target_impacts_);
    a(resolved_impacts_);
    a(aborted_resolved_);
    a(deferred_emissions_);
    a(next_shot_id_);
    if constexpr (Archive::reading) {
      if constexpr (requires { pairs_.invalidate(); }) pairs_.invalidate();
      forced_stamp_ = no_forced_list;
      quiet_stamp_ = no_forced_list;
      forget_speed_bound();
      // The free shots' certificates are not saved: every one is due at the next macro step.
      if constexpr (has_shot_shot)
        free_wake_.assign(ballistic_.size(), -std::numeric_limits<T>::infinity());
    }
  }

  /// Calls `flush()` on every observer that has one.
  void flush_observers() {
    std::apply([](auto&... o) { (flush_one(o), ...); }, observers_);
  }

private:
  template <class O>
  static void flush_one(O& o) {
    if constexpr (requires { o.flush(); }) o.flush();
  }
  template <class O>
  void notify_step(O& o) const {
    if constexpr (requires { o.on_step(*this); }) o.on_step(*this);
  }

  template <class Callback>
  StopReason run_steps(const StopConditions<T>& stop, Callback& callback) {
    for (std::uint64_t k = 0;; ++k) {
      if (time_ >= stop.simulated_time) return StopReason::simulated_time;
      if (shots_emitted_ >= stop.shots_emitted) return StopReason::shots_emitted;
      if (target_impacts_ >= stop.target_impacts) return StopReason::target_impacts;
      if (stop.drained && shots_emitted_ >= settings_.shot_limit && store_.empty() &&
          ballistic_.empty())
        return StopReason::drained;
      if (k >= stop.steps) return StopReason::steps;
      step();
      if constexpr (std::is_same_v<std::invoke_result_t<Callback&, const Simulation&>, bool>) {
        if (!callback(std::as_const(*this))) return StopReason::callback;
      } else {
        callback(std::as_const(*this));
      }
    }
  }

public:

  [[nodiscard]] T time() const noexcept { return time_; }
  [[nodiscard]] std::uint64_t steps() const noexcept { return steps_; }
  /// Sum over steps of the particles present at the step's end.
  [[nodiscard]] std::uint64_t particle_steps() const noexcept { return particle_steps_; }
  /// Shots that entered the scene (at most the shot limit).
  [[nodiscard]] std::size_t shots_emitted() const noexcept { return shots_emitted_; }
  [[nodiscard]] std::size_t shots_removed() const noexcept { return shots_removed_; }
  /// Shot-target contact episodes that have ended.
  [[nodiscard]] std::size_t target_impacts() const noexcept { return target_impacts_; }
  /// Of those, the ones integrated as resolved contacts.
  [[nodiscard]] std::size_t resolved_target_impacts() const noexcept { return resolved_impacts_; }
  /// Resolved contacts handed back to dt-sampling because another shot came into reach.
  [[nodiscard]] std::size_t aborted_resolved_contacts() const noexcept { return aborted_resolved_; }
  [[nodiscard]] const SceneSettings<T>& settings() const noexcept { return settings_; }
  /// The shots that take the fine step: all shots, unless multi-rate stepping is on.
  [[nodiscard]] const ParticleStore<T>& particles() const noexcept { return store_; }
  /// With multi-rate stepping, the shots in free flight over the current macro step (their
  /// state is at time()); empty otherwise.
  [[nodiscard]] const ParticleStore<T>& ballistic_particles() const noexcept { return ballistic_; }
  /// Shots in the scene now.
  [[nodiscard]] std::size_t shots_in_flight() const noexcept {
    return store_.size() + ballistic_.size();
  }
  /// Sum over fine steps of the shots that took them (with multi-rate stepping, less than
  /// particle_steps(), which counts every shot at every fine step).
  [[nodiscard]] std::uint64_t fine_particle_steps() const noexcept { return fine_particle_steps_; }
  /// Emitted shots that had to wait at the nozzle because a shot was in their place.
  [[nodiscard]] std::size_t deferred_emissions() const noexcept { return deferred_emissions_; }
  /// The shots of particles() that the last step may have changed other than by a quiet drift,
  /// ascending; nullptr when that is not known (any shot may have changed). A shot left out
  /// only drifted by dt with the velocity and angular velocity it had after the step before,
  /// and it is inside the domain and farther from the target than that step's contact test
  /// looks (so neither touching nor behind it). The run-time guards, called after every step,
  /// check only these shots when the list is there: the others passed every check earlier.
  /// Known after a fine step without gravity or multi-rate stepping, from the second step on
  /// (any target: a mesh is tested as the Box that holds it).
  [[nodiscard]] const std::vector<std::uint32_t>* shots_to_check() const noexcept {
    return checked_step_ == steps_ && quiet_stamp_ == store_.changes() ? &checked_ : nullptr;
  }
  /// Mutable access for users who drive the scene; changing positions is their responsibility.
  [[nodiscard]] ParticleStore<T>& particles() noexcept {
    forced_stamp_ = no_forced_list;  // the caller may set forces: the next steps clear them all
    quiet_stamp_ = no_forced_list;   // ... and states: every shot is looked at again
    forget_speed_bound();            // ... and moves
    return store_;
  }
  [[nodiscard]] EmitterT& emitter() noexcept { return emitter_; }
  [[nodiscard]] const EmitterT& emitter() const noexcept { return emitter_; }
  [[nodiscard]] const Pairs& pair_source() const noexcept { return pairs_; }
  [[nodiscard]] const Law& law() const noexcept { return law_; }
  [[nodiscard]] observer_storage& observers() noexcept { return observers_; }
  [[nodiscard]] const observer_storage& observers() const noexcept { return observers_; }
  template <class O>
  [[nodiscard]] O& observer() noexcept {
    return std::get<O>(observers_);
  }
  template <class O>
  [[nodiscard]] const O& observer() const noexcept {
    return std::get<O>(observers_);
  }
  [[nodiscard]] const EnergyLedger<T>& energy() const noexcept { return energy_; }
  /// Contact episodes open now.
  [[nodiscard]] std::size_t open_target_contacts() const noexcept {
    return target_.size() + resolved_.size();
  }
  [[nodiscard]] std::size_t open_shot_contacts() const noexcept {
    if constexpr (has_shot_shot) return shot_.size();
    else return 0;
  }
  [[nodiscard]] const spot_storage& spot_counter() const noexcept { return spots_; }

  /// The deepest contact of the last force evaluation: overlap / radius (of the smaller shot
  /// for a shot-shot contact; 0 when nothing touched) and the id of a shot in it.
  struct DeepestContact {
    T overlap_fraction = T(0);
    id_type shot_id = 0;
  };
  [[nodiscard]] const DeepestContact& deepest_contact() const noexcept { return deepest_; }

  /// Translational plus rotational kinetic energy of all shots (J).
  [[nodiscard]] T kinetic_energy() const noexcept {
    return store_.kinetic_energy() + ballistic_.kinetic_energy();
  }

private:
  /// Whether forced_ lists every shot whose force or torque may be non-zero: no gravity, and
  /// the particle store has had no add or removal since the evaluation that listed them.
  [[nodiscard]] bool sparse_forces() const noexcept {
    return !has_gravity_ && forced_stamp_ == store_.changes();
  }
  void mark_forced(std::uint32_t i) {
    if (forced_flag_[i]) return;
    forced_flag_[i] = 1;
    forced_.push_back(i);
  }


  /// Shot i's velocity and angular velocity half-way through a kick by h: the ones a contact's
  /// and gravity's work over the kick is booked with.
  Vector3 half_kicked_velocity(std::uint32_t i, T h) const noexcept {
    return Vector3(store_.velocity[i] + (h / (T(2) * store_.mass(i))) * store_.force[i]);
  }
  Vector3 half_kicked_spin(std::uint32_t i, T h) const noexcept {
    return Vector3(store_.angular_velocity[i] +
                   (h * store_.inverse_inertia(i) / T(2)) * store_.torque[i]);
  }

  /// Books each contact's and gravity's share of this kick's kinetic-energy change, then kicks;
  /// with `and_drift`, each shot also drifts by the step dt with its kicked velocity in the
  /// same pass (the arithmetic of kick(h) then drift(dt)).
  template <bool and_drift = false>
  void kick(T h) {
    const std::size_t n = store_.size();
    for (auto& [id, e] : target_) {
      const T w = h * (e.force_i.dot(half_kicked_velocity(e.index_i, h)) +
                       e.torque_i.dot(half_kicked_spin(e.index_i, h)));
      e.work += w;
      energy_.shot_target_work += w;
    }
    if constexpr (has_shot_shot) {
      // Each episode's share over threads, their sum in episode order (core/threads.hpp).
      const std::size_t episodes = shot_.size();
      if (episodes > 0) {
        grow_to(episode_work_, episodes);
        for_chunks(settings_.threads, episodes, min_per_thread,
                   [this, h](std::size_t b, std::size_t e) { episode_work_in(b, e, h); });
        for (std::size_t k = 0; k < episodes; ++k) energy_.shot_shot_work += h * episode_work_[k];
      }
    }
    if (has_gravity_) {
      T w = T(0);
      for (std::size_t i = 0; i < n; ++i)
        w += store_.mass(i) * settings_.gravity.dot(half_kicked_velocity(std::uint32_t(i), h));
      energy_.gravity_work += h * w;
    }
    if (sparse_forces()) {
      // Every other shot's force and torque are zero: its kick would add zeros. The same
      // arithmetic on the pushed shots, then the drift of all of them with their new velocity
      // (no gravity here: the free flight's x += dt v).
      const KickArrays a(store_);
      for (const std::uint32_t i : forced_) a.kick(i, h);
      for (const std::uint32_t i : forced_) note_speed(i);
      if constexpr (and_drift) fly_ballistically(store_, settings_.time_step);
      return;
    }
    forget_speed_bound();
    for_chunks(settings_.threads, n, min_per_thread,
               [this, h](std::size_t b, std::size_t e) { kick_shots_in<and_drift>(b, e, h); });
  }

  /// The arrays of the kick: h / m and h I^-1 once per shot (the values each component's
  /// update used before), the three components then updated in turn.
  struct KickArrays {
    T *vx, *vy, *vz, *wx, *wy, *wz;
    const T *fx, *fy, *fz, *tx, *ty, *tz, *m, *inv_i;
    explicit KickArrays(ParticleStore<T>& s) noexcept
        : vx(s.velocity.x()), vy(s.velocity.y()), vz(s.velocity.z()),
          wx(s.angular_velocity.x()), wy(s.angular_velocity.y()), wz(s.angular_velocity.z()),
          fx(s.force.x()), fy(s.force.y()), fz(s.force.z()), tx(s.torque.x()),
          ty(s.torque.y()), tz(s.torque.z()), m(s.mass()), inv_i(s.inverse_inertia()) {}
    void kick(std::size_t i, T h) const noexcept {
      const T h_over_m = h / m[i], h_inv_i = h * inv_i[i];
      vx[i] += h_over_m * fx[i];
      vy[i] += h_over_m * fy[i];
      vz[i] += h_over_m * fz[i];
      wx[i] += h_inv_i * tx[i];
      wy[i] += h_inv_i * ty[i];
      wz[i] += h_inv_i * tz[i];
    }
  };
  /// The kick of the shots [begin, end) by h, with and_drift their drift by dt in the same
  /// pass: one pass over the arrays (core/threads.hpp: one compiled copy for any thread count).
  template <bool and_drift>
  PEENDEM_NOINLINE void kick_shots_in(std::size_t begin, std::size_t end, T h) noexcept {
    const KickArrays a(store_);
    T *x = store_.position.x(), *y = store_.position.y(), *z = store_.position.z();
    const T dt = settings_.time_step;
    // The arrays are distinct allocations; the pragma spares the compiler's 14-pointer overlap
    // test, which it gives up on (the loop would stay scalar).
#if defined(__clang__)
#pragma clang loop vectorize(assume_safety)
#elif defined(__GNUC__)
#pragma GCC ivdep
#endif
    for (std::size_t i = begin; i < end; ++i) {
      a.kick(i, h);
      if constexpr (and_drift) drift_shot(x, y, z, a.vx, a.vy, a.vz, i, dt);
    }
  }
  /// Each shot-shot episode [begin, end)'s share of a kick by h: its work grows by h times its
  /// power (at the half-kicked velocities), which episode_work_ keeps for the ledger's sum.
  PEENDEM_NOINLINE void episode_work_in(std::size_t begin, std::size_t end, T h) noexcept {
    if constexpr (has_shot_shot) {
      for (std::size_t k = begin; k < end; ++k) {
        auto& e = (shot_.begin() + k)->second;
        const T power =
            e.force_i.dot(half_kicked_velocity(e.index_i, h) - half_kicked_velocity(e.index_j, h)) +
            e.torque_i.dot(half_kicked_spin(e.index_i, h)) +
            e.torque_j.dot(half_kicked_spin(e.index_j, h));
        e.work += h * power;
        episode_work_[k] = power;
      }
    }
  }

  /// The pair source's update. Without gravity or multi-rate stepping, a HashedCellList also
  /// gets a bound on this step's travel, so it measures the shots' moves only when the bounds
  /// since its last measurement could add up to half its skin (same list, same rebuilds).
  /// The bound: dt times a bound on every shot's speed (relative to the list's frame when it
  /// takes one, travel_speed_squared; kept by note_speed at each change of a velocity: the
  /// kicks of the pushed shots, a new shot, a resolved contact's sample; measured afresh after
  /// each rebuild or repair), plus the resolved contacts' jumps
  /// (note_jump), a relative 1e-9 (64 eps for float), and 16 eps of the domain's largest
  /// coordinate for the drift's rounding. Whatever else moves shots (mutable particles(), a
  /// checkpoint, a ballistic jump, a kick of all shots) forgets the bound: the next update
  /// measures.
  void update_pairs() {
    if constexpr (pairs_take_travel) {
      if (!has_gravity_ && !settings_.multi_rate.enabled()) {
        const T dt = settings_.time_step;
        const T slack = std::max(T(1e-9), T(64) * std::numeric_limits<T>::epsilon());
        const T travel =  // unknown: infinite, which measures
            travel_.speed_known
                ? (dt * travel_.speed + travel_.jump) * (T(1) + slack) +
                      travel_.drift_rounding
                : std::numeric_limits<T>::infinity();
        bool changed;
        if constexpr (pairs_take_frame) changed = pairs_.update(store_, travel, dt);
        else changed = pairs_.update(store_, travel);
        travel_.jump = T(0);
        if (changed || !travel_.speed_known) measure_speed_bound();
        return;
      }
    }
    pairs_.update(store_);
  }
  /// Shot i's velocity changed: a kept bound takes its speed (a NaN poisons it).
  void note_speed(std::size_t i) noexcept {
    if constexpr (pairs_take_travel) {
      if (!travel_.speed_known) return;
      const T speed_squared = travel_speed_squared(i);
      if (!(speed_squared <= travel_.speed_squared)) travel_.set_speed_squared(speed_squared);
    }
  }
  /// A shot was moved by d other than by its drift (kept while the bound is).
  void note_jump(const Vector3& d) noexcept {
    if constexpr (pairs_take_travel) {
      if (!travel_.speed_known) return;
      const T length = d.cwiseAbs().sum();
      if (!(length <= travel_.jump)) travel_.jump = length;
    }
  }
  void forget_speed_bound() noexcept {
    if constexpr (pairs_take_travel) travel_.speed_known = false;
  }
  /// The bound from all shots' velocities now (NaN if one is NaN).
  void measure_speed_bound() noexcept {
    if constexpr (pairs_take_travel) {
      T bound = T(0);
      std::uint32_t not_numbers = 0;
      for (std::size_t i = 0; i < store_.size(); ++i) {
        const T speed_squared = travel_speed_squared(i);
        bound = std::max(bound, speed_squared);
        not_numbers += speed_squared != speed_squared;
      }
      travel_.set_speed_squared(not_numbers ? std::numeric_limits<T>::quiet_NaN() : bound);
      travel_.speed_known = true;
    }
  }

  /// Shot i's squared speed relative to the pair list's frame (at rest if it takes none): its
  /// drift by dt moves it dt times that speed in the frame.
  T travel_speed_squared(std::size_t i) const noexcept {
    Vector3 v = store_.velocity[i];
    if constexpr (pairs_take_frame) {
      const auto& u = pairs_.frame_velocity();
      v -= Vector3(u[0], u[1], u[2]);
    }
    return v.squaredNorm();
  }
  /// |vx| + |vy| + |vz| of shot i of s: at least its speed, and what its drift by dt covers
  /// along a path, over dt.
  static T path_speed(const ParticleStore<T>& s, std::size_t i) noexcept {
    return path_speed_of(s.velocity.x()[i], s.velocity.y()[i], s.velocity.z()[i]);
  }
  /// |vx| + |vy| + |vz| of T or of an xsimd batch of shots.
  template <class S>
  static S path_speed_of(const S& vx, const S& vy, const S& vz) noexcept {
    using std::abs;
    return abs(vx) + abs(vy) + abs(vz);
  }

  /// The drift of shot i of the arrays by h: x += h v.
  static void drift_shot(T* x, T* y, T* z, const T* vx, const T* vy, const T* vz, std::size_t i,
                         T h) noexcept {
    x[i] += h * vx[i];
    y[i] += h * vy[i];
    z[i] += h * vz[i];
  }

  /// Removes the shots of s (the particle store or the ballistic one) outside the domain, from
  /// the last index down (a removal moves the last shot, already checked, into the hole). A
  /// test of all in xsimd batches comes first: usually none is outside.
  /// With `only_due` (quiet shots, find_due), only the shots due() lists can be outside.
  /// Returns whether a shot was removed.
  bool remove_outside(ParticleStore<T>& s, bool only_due = false) {
    const std::size_t n = s.size();
    const DomainBounds domain = domain_bounds();
    const T *x = s.position.x(), *y = s.position.y(), *z = s.position.z();
    bool outside = false;
    if (only_due) {
      for (const std::uint32_t i : due()) outside |= !domain.contains(x[i], y[i], z[i]);
    } else {
      using B = xsimd::batch<T>;
      std::size_t i = 0;
      for (; i + B::size <= n; i += B::size)
        outside |= !xsimd::all(domain.contains(B::load_unaligned(x + i),
                                               B::load_unaligned(y + i), B::load_unaligned(z + i)));
      for (; i < n; ++i) outside |= !domain.contains(x[i], y[i], z[i]);
    }
    if (!outside) return false;
    for (std::size_t i = n; i-- > 0;) {
      if (domain.contains(x[i], y[i], z[i])) continue;
      require_finite_state(s, i);
      energy_.removed += s.kinetic_energy(i);
      ++shots_removed_;
      resolved_.erase(s.id(i));  // (a shot on a resolved contact is at the target; none flies)
      // An open contact of this shot ends at this step's evaluation.
      if (&s == &store_) remove_from_store(i);
      else remove_from_ballistic(i);
      x = s.position.x(), y = s.position.y(), z = s.position.z();
    }
    return true;
  }

  /// The particle store's add and remove_at, with the quiet shots' wakes (list_near_wall)
  /// kept valid: a new shot is due at once, and a removal moves the last shot's wake into the
  /// hole, as the store moves the shot.
  void add_to_store(const ParticleInit<T>& p, id_type id) {
    const bool quiet = quiet_stamp_ == store_.changes();
    store_.add(p, id);
    note_speed(store_.size() - 1);
    if (!quiet) return;
    wake_.push_back(0);
    wake_block_min_.resize(wake_blocks(wake_.size()), std::numeric_limits<double>::infinity());
    set_wake(std::uint32_t(wake_.size() - 1), 0);
    quiet_stamp_ = store_.changes();
  }
  void remove_from_store(std::size_t i) {
    const bool quiet = quiet_stamp_ == store_.changes();
    store_.remove_at(i);
    if (!quiet) return;
    const double moved = wake_.back();
    wake_.pop_back();  // (the last block's minimum may be its wake: low, which costs a look)
    if (i < wake_.size()) set_wake(std::uint32_t(i), moved);
    wake_block_min_.resize(wake_blocks(wake_.size()));
    quiet_stamp_ = store_.changes();
  }

  /// The ballistic store's remove_at, with the free shots' certificates moved as the shots are.
  void remove_from_ballistic(std::size_t i) {
    ballistic_.remove_at(i);
    if constexpr (has_shot_shot) {
      free_wake_[i] = free_wake_.back();
      free_wake_.pop_back();
    }
  }

  /// Two touching shots' contact geometry and relative velocity at the contact point.
  struct PairContact {
    T overlap, arm_i, arm_j;
    Vector3 normal, v_rel;  ///< normal from j to i; v_rel of i against j
  };
  PairContact pair_contact(std::uint32_t i, std::uint32_t j) const noexcept {
    PairContact c;
    const Vector3 d = touching_offset(i, j);
    const T reach = store_.radius(i) + store_.radius(j);
    const T dist = std::sqrt(d.squaredNorm());
    c.normal = dist > T(0) ? Vector3(d / dist) : Vector3(Vector3::UnitZ());
    c.overlap = reach - dist;
    c.arm_i = store_.radius(i) - c.overlap / 2, c.arm_j = store_.radius(j) - c.overlap / 2;
    const Vector3 wi = store_.angular_velocity[i], wj = store_.angular_velocity[j];
    c.v_rel = Vector3(store_.velocity[i] - store_.velocity[j]) - (c.arm_i * wi).cross(c.normal) -
              (c.arm_j * wj).cross(c.normal);
    return c;
  }
  static constexpr std::uint32_t no_episode = ~std::uint32_t(0);
  /// Makes v at least n long (a pass's scratch: only its first n are used).
  template <class V>
  static void grow_to(std::vector<V>& v, std::size_t n) {
    if (v.size() < n) v.resize(n);
  }
  detail::PairIdKey pair_id_key(std::uint32_t i, std::uint32_t j) const noexcept {
    const id_type id_i = store_.id(i), id_j = store_.id(j);
    return {std::min(id_i, id_j), std::max(id_i, id_j)};
  }
  /// The force pass's step 1 for its pairs [begin, end) (touching_): each one's open episode,
  /// or no_episode, into pair_found_. It only reads the episodes: the one after the last found
  /// is tried first, as the episodes are kept in the order the pass meets them.
  PEENDEM_NOINLINE void find_pair_episodes(std::size_t begin, std::size_t end) noexcept {
    const auto view = pairs_.pairs();
    const std::size_t size = shot_.size();
    std::size_t next = begin;  // where it is if every pair before has an episode
    for (std::size_t m = begin; m < end; ++m) {
      const std::uint32_t k = touching_[m];
      const detail::PairIdKey key = pair_id_key(view.first(k), view.second(k));
      const std::size_t index =
          next < size && (shot_.begin() + next)->first == key ? next : shot_.index_of(key);
      pair_found_[m] = index < size ? std::uint32_t(index) : no_episode;
      if (index < size) next = index + 1;
    }
  }
  /// The force pass's step 2 for its pairs [begin, end) (pair_order_): each pair's law, its
  /// force and torques kept in its episode, its overlap in pair_overlap_fraction_.
  PEENDEM_NOINLINE void evaluate_pair_laws(std::size_t begin, std::size_t end) noexcept {
    const T dt = settings_.time_step;
    const auto view = pairs_.pairs();
    for (std::size_t m = begin; m < end; ++m) {
      PairEpisode& e = (shot_.begin() + pair_order_[m])->second;
      const std::uint32_t i = view.first(touching_[m]), j = view.second(touching_[m]);
      e.index_i = i;
      e.index_j = j;
      e.id_i = store_.id(i);
      e.id_j = store_.id(j);
      const PairContact c = pair_contact(i, j);
      pair_overlap_fraction_[m] = c.overlap / std::min(store_.radius(i), store_.radius(j));
      const auto f =
          law_.evaluate(e.coefficients, kinematics(c.overlap, c.normal, c.v_rel), e.history, dt);
      const Vector3 ft(f.tangential.x, f.tangential.y, f.tangential.z);
      const Vector3 nxft = c.normal.cross(ft);
      e.force_i = Vector3(f.total.x, f.total.y, f.total.z);
      e.torque_i = -c.arm_i * nxft;
      e.torque_j = -c.arm_j * nxft;
      e.peak_normal_force = std::max(e.peak_normal_force, T(f.normal_force));
      e.last_step = steps_;
      ++e.steps_in_contact;
    }
  }

  void note_overlap(T fraction, id_type id) noexcept {
    if (!(fraction <= deepest_.overlap_fraction)) deepest_ = {fraction, id};  // NaN wins too
  }

  static ContactKinematics<T> kinematics(T overlap, const Vector3& n, const Vector3& v) {
    return {overlap, {n.x(), n.y(), n.z()}, {v.x(), v.y(), v.z()}};
  }

  /// Shot i's centre less shot j's, as the contact tests compute it.
  Vector3 touching_offset(std::uint32_t i, std::uint32_t j) const noexcept {
    const T *x = store_.position.x(), *y = store_.position.y(), *z = store_.position.z();
    return {x[i] - x[j], y[i] - y[j], z[i] - z[j]};
  }
  /// touching_: the candidate pairs (their index in the pair view, ascending) whose spheres
  /// overlap now (note_if_touching), for the force pass and the check of the resolved contacts
  /// before it.
  void list_touching_pairs() {
    touching_.clear();
    // A HashedCellList names the few candidates that can touch (the others' gaps at its
    // references, or when it last found them apart, exceed what the moves since could close),
    // over chunks of the list when there are threads (core/threads.hpp).
    if constexpr (pairs_search_ranges) {
      pairs_.begin_possible_contacts();
      const std::size_t n = pairs_.pairs().size();
      const std::size_t chunks = chunk_count(settings_.threads, n, min_candidates_per_thread);
      if (chunks == 1) {
        list_touching_in(0, n, touching_);
        return;
      }
      touching_parts_.resize(chunks);
      for_numbered_chunks(settings_.threads, n, min_candidates_per_thread,
                          [this](std::size_t chunk, std::size_t begin, std::size_t end) {
                            touching_parts_[chunk].clear();
                            list_touching_in(begin, end, touching_parts_[chunk]);
                          });
      for (const auto& part : touching_parts_)
        touching_.insert(touching_.end(), part.begin(), part.end());
    } else {
      const auto test = [this](std::size_t k) { return note_if_touching(k, touching_); };
      if constexpr (requires { pairs_.for_each_possible_contact(test); })
        pairs_.for_each_possible_contact(test);
      else
        for (std::size_t k = 0; k < pairs_.pairs().size(); ++k) test(k);
    }
  }
  /// Whether candidate pair k's spheres overlap now (a NaN distance does not); appends k to
  /// `out` if so. It reads the coordinate arrays directly (the strided Map of position[i] cost
  /// ~25 instructions a candidate more).
  bool note_if_touching(std::size_t k, std::vector<std::uint32_t>& out) const {
    const auto view = pairs_.pairs();
    const std::uint32_t i = view.first(k), j = view.second(k);
    const T reach = store_.radius(i) + store_.radius(j);
    const bool touching = touching_offset(i, j).squaredNorm() < reach * reach;
    if (touching) out.push_back(std::uint32_t(k));
    return touching;
  }
  /// list_touching_pairs over the HashedCellList's candidates [begin, end), appended to `out`
  /// (only an allocation failure could throw, which would end the program in a parallel pass).
  PEENDEM_NOINLINE void list_touching_in(std::size_t begin, std::size_t end,
                                         std::vector<std::uint32_t>& out) {
    if constexpr (pairs_search_ranges)
      pairs_.for_each_possible_contact_in(
          store_, begin, end, [&](std::size_t k) { return note_if_touching(k, out); });
  }

  void evaluate_forces() {
    // Only the shots a contact pushed last time have a force to clear, as long as every index
    // still names the same shot; else (and with gravity, which pushes every shot) all of them.
    if (sparse_forces()) {
      for (const std::uint32_t i : forced_) {
        store_.force.set(i, Vector3::Zero());
        store_.torque.set(i, Vector3::Zero());
        forced_flag_[i] = 0;
      }
    } else {
      store_.clear_forces();
      forced_flag_.assign(store_.size(), 0);
    }
    forced_.clear();
    forced_stamp_ = store_.changes();
    deepest_ = {};
    const std::size_t n = store_.size();
    if (has_gravity_)
      for (std::size_t i = 0; i < n; ++i) store_.force.set(i, store_.mass(i) * settings_.gravity);

    if constexpr (has_shot_shot) {
      list_touching_pairs();
      if (!resolved_.empty()) abort_crowded_resolved_contacts();
    }
    std::visit([&](const auto& wall) { target_contacts(wall); }, settings_.target);

    if constexpr (has_shot_shot)
      if (!touching_.empty()) push_touching_pairs();
    // A pushed shot's velocity changes in the kicks: its quiet steps are over.
    if (quiet_stamp_ == store_.changes())
      for (const std::uint32_t i : forced_) set_wake(i, 0);
  }

  /// The shot-shot part of the force pass: the touching pairs' episodes, laws and forces.
  void push_touching_pairs() {
    const auto view = pairs_.pairs();
    // The episodes are kept in the order this pass meets them (below), so it reads them one
    // after another: a dense bed's 1e5 shots hold ~1.5e5 episodes, far beyond the caches.
    std::size_t hint = 0, misses = 0;
    const std::size_t count = touching_.size();
    // (grown, never shrunk: only the first `count` of each are this pass's)
    grow_to(pair_found_, count);
    grow_to(pair_order_, count);
    grow_to(pair_overlap_fraction_, count);
    // 1. Each touching pair's episode: the open ones found (over threads), then the new
    // ones begun in the order of touching_, as one pass of try_emplace_near would.
    for_chunks(settings_.threads, count, min_per_thread,
               [this](std::size_t begin, std::size_t end) { find_pair_episodes(begin, end); });
    for (std::size_t m = 0; m < count; ++m) {
      std::size_t index = pair_found_[m];
      if (index == no_episode) {  // appended; the hint stays
        const std::uint32_t i = view.first(touching_[m]), j = view.second(touching_[m]);
        const auto it = shot_.try_emplace(pair_id_key(i, j)).first;
        index = std::size_t(it - shot_.begin());
        misses += index != hint;
        const PairContact c = pair_contact(i, j);
        start_pair_episode(it->second, i, j, -c.v_rel.dot(c.normal));
      } else {
        misses += index != hint;
        hint = index + 1;
      }
      pair_order_[m] = std::uint32_t(index);
    }
    // 2. The contact law of each pair, writing only its own episode (over threads).
    for_chunks(settings_.threads, count, min_per_thread,
               [this](std::size_t begin, std::size_t end) { evaluate_pair_laws(begin, end); });
    // 3. Their forces onto the shots, in the order of touching_.
    for (std::size_t m = 0; m < count; ++m) {
      const PairEpisode& e = (shot_.begin() + pair_order_[m])->second;
      const std::uint32_t i = e.index_i, j = e.index_j;
      note_overlap(pair_overlap_fraction_[m], e.id_i);
      store_.force[i] += e.force_i;
      store_.force[j] -= e.force_i;
      store_.torque[i] += e.torque_i;
      store_.torque[j] += e.torque_j;
      mark_forced(i);
      mark_forced(j);
    }
    // Out of order (new episodes are appended, ended ones replaced by the last): restore
    // this pass's order; the untouched episodes, about to end, go to the back.
    if (4 * misses > count) {
      pair_order_.resize(count);
      shot_.reorder(pair_order_);
    }
  }

  /// Analytic walls. A branch-free pass over the particle arrays (list_near_wall) lists the
  /// few shots near the wall; the exact test below runs on those only, and wall_contacts_ is
  /// filled for the ones it finds near (near_wall_ lists them, ascending). The shots left out
  /// are the ones the exact test would find far: no contact, and no resolved contact can
  /// start (their entry would have normal zero, no approach), so resolve_new_target_contacts
  /// reads only the listed entries.
  template <class Wall>
  void target_contacts(const Wall& wall) {
    const T dt = settings_.time_step;
    const bool keep = settings_.resolved_steps_per_contact > 0;
    if (keep && wall_contacts_.size() < store_.size()) wall_contacts_.resize(store_.size());
    const std::size_t listed = list_near_wall(wall);
    std::size_t kept = 0;
    for (std::size_t k = 0; k < listed; ++k) {
      const std::uint32_t i = near_wall_[k];
      const T radius = store_.radius(i);
      const Vector3 centre = store_.position[i];
      if constexpr (requires { wall.gap(centre, radius); }) {
        // Far from the wall (beyond what this step's approach could close): no contact, and
        // no resolved contact can start (normal zero: no approach).
        const T gap = wall.gap(centre, radius);
        if (gap > T(2) * dt * store_.velocity[i].norm()) continue;
      }
      const WallContact<T> contact = wall.contact(centre, radius);
      near_wall_[kept++] = i;
      if (keep) wall_contacts_[i] = contact;  // positions do not change before the next drift
      if (!contact.touching()) continue;
      if (!resolved_.empty() && resolved_.count(store_.id(i))) continue;  // on its trajectory
      apply_target_contact(i, contact, 0);
    }
    near_count_ = kept;
  }

  /// Fills near_wall_ with, in ascending order, every shot whose true gap to the wall could be
  /// within 2 dt |v| (the exact test's "near"), and returns their number. Conservative: a bound
  /// from below on the gap (exact for Box and Plane, the signed distance for a Rectangle, which
  /// a point beyond its border only exceeds), |v| bounded by |vx| + |vy| + |vz|, and a relative
  /// margin of 1024 eps that dwarfs the few-eps rounding of either computation; a NaN lists
  /// the shot (a mesh target is listed as the Box that holds it, mesh_box_). Other walls list
  /// every shot. One pass of xsimd batches (the tail as scalars, the same formula) sets a flag
  /// (1 or 0, as a T) per shot, a second collects the set flags, skipping groups of eight that
  /// are all zero (most shots are far). Written as plain loops, GCC 12 kept the selects as
  /// branches and did not vectorise the pass for AVX2.
  ///
  /// Quiet shots: without gravity the shots no contact pushed fly straight at a constant
  /// velocity, so a shot this test finds far stays far, and inside the domain, for as many
  /// steps as its distance to both allows at its speed (quiet_steps). wake_[i] is the first
  /// step at which shot i must be tested again; a pass over all shots fills it, and while the
  /// particle set stays the same (quiet_stamp_) the next steps test only the shots due
  /// (find_due), with the same formula. The list is the same as a pass over all would give.
  template <class Wall>
  std::size_t list_near_wall(const Wall& wall) {
    const std::size_t n = store_.size();
    constexpr bool prefiltered = std::is_same_v<Wall, Box<T>> || std::is_same_v<Wall, Plane<T>> ||
                                 std::is_same_v<Wall, Rectangle<T>>;
    if constexpr (!prefiltered) {
      if (near_wall_.size() < n) near_wall_.resize(n);
      for (std::size_t i = 0; i < n; ++i) near_wall_[i] = std::uint32_t(i);
      return n;
    } else {
      const std::size_t words = (n + 7) / 8;
      // Room for the collection's branch-free writes, up to the last group of eight's end
      // (grown only: shrunk, each step's regrowth cleared the room again).
      if (near_wall_.size() < 8 * words) near_wall_.resize(8 * words);
      if (near_flag_.size() < 8 * words) near_flag_.resize(8 * words);
      T* flag = near_flag_.data();
      const T two_dt = T(2) * settings_.time_step;
      const T margin = T(1024) * std::numeric_limits<T>::epsilon();
      const T *x = store_.position.x(), *y = store_.position.y(), *z = store_.position.z();
      const T *vx = store_.velocity.x(), *vy = store_.velocity.y(), *vz = store_.velocity.z();
      const T* r = store_.radius();
      const auto frame = wall_frame(wall);  // (no structured binding: the lambda below reads it)
      const Vector3 lo = frame.first, hi = frame.second;
      // Shots i .. i + lanes of S (xsimd::batch<T> or T).
      const auto flag_shots = [&]<class S>(std::size_t i) {
        using std::abs;
        const auto load = [i](const T* p) { return load_lanes<S>(p, i); };
        const S xi = load(x), yi = load(y), zi = load(z);
        const S reach = load(r) + two_dt * path_speed_of(load(vx), load(vy), load(vz));
        S near;
        if constexpr (std::is_same_v<Wall, Box<T>>) {
          // Distance beyond the box along one axis, 0 within (select order: NaN stays NaN).
          const auto beyond = [](const S& below, const S& above) {
            const S d = select(below > above, below, above);
            return select(S(T(0)) > d, S(T(0)), d);
          };
          const S dx = beyond(lo[0] - xi, xi - hi[0]);
          const S dy = beyond(lo[1] - yi, yi - hi[1]);
          const S dz = beyond(lo[2] - zi, zi - hi[2]);
          near = select((dx * dx + dy * dy + dz * dz) * (T(1) - margin) > reach * reach, S(T(0)),
                        S(T(1)));
        } else {
          const S dx = xi - lo[0], dy = yi - lo[1], dz = zi - lo[2];
          const S s = hi[0] * dx + hi[1] * dy + hi[2] * dz;
          const S scale = abs(dx) + abs(dy) + abs(dz) + reach;
          near = select(s - reach > margin * scale, S(T(0)), S(T(1)));
        }
        if constexpr (std::is_same_v<S, T>) flag[i] = near;
        else near.store_unaligned(flag + i);
      };
      const double now = double(steps_);
      std::uint32_t* out = near_wall_.data();
      std::size_t count = 0;
      if (quiet_ready()) {
        for (const std::uint32_t i : due()) {
          flag_shots.template operator()<T>(i);
          const bool near = flag[i] != T(0);
          out[count] = i;
          count += near;
          set_wake(i, now + 1 + (near ? 0 : quiet_steps(wall, i)));
        }
        return count;
      }
      for (std::size_t i = n; i < 8 * words; ++i) flag[i] = T(0);
      using B = xsimd::batch<T>;
      std::size_t i = 0;
      for (; i + B::size <= n; i += B::size) flag_shots.template operator()<B>(i);
      for (; i < n; ++i) flag_shots.template operator()<T>(i);
      // (Multi-rate stepping keeps the far shots out of the particle store already: its few
      // fine-stepped shots are mostly near, and tracking them costs more than it saves.)
      if (!has_gravity_ && !settings_.multi_rate.enabled()) {
        wake_.resize(n);
        wake_block_min_.assign(wake_blocks(n), std::numeric_limits<double>::infinity());
        for (std::size_t j = 0; j < n; ++j)
          set_wake(std::uint32_t(j), now + 1 + (flag[j] != T(0) ? 0 : quiet_steps(wall, j)));
        quiet_stamp_ = store_.changes();
        due_step_ = no_forced_list;  // this step's due(), if any, is from before a change
      }
      for (std::size_t w = 0; w < words; ++w) {
        const T* f = flag + 8 * w;
        if (f[0] + f[1] + f[2] + f[3] + f[4] + f[5] + f[6] + f[7] == T(0)) continue;
        for (std::size_t k = 0; k < 8; ++k) {
          out[count] = std::uint32_t(8 * w + k);
          count += f[k] != T(0);
        }
      }
      return count;
    }
  }

  /// list_near_wall's description of an analytic wall: a Box's corners; a Plane's or a
  /// Rectangle's point (its centre) and normal.
  template <class Wall>
  static std::pair<Vector3, Vector3> wall_frame(const Wall& wall) {
    if constexpr (std::is_same_v<Wall, Box<T>>) return {wall.min_corner(), wall.max_corner()};
    else if constexpr (std::is_same_v<Wall, Plane<T>>) return {wall.point(), wall.normal()};
    else return {wall.centre(), wall.normal()};
  }

  /// Steps after this one for which shot i, flying straight on at its velocity, stays
  /// inside the domain and far from the wall by list_near_wall's test. Two bounds on each of
  /// the wall's and the domain's steps, of which it takes the larger: its distance to the wall
  /// beyond that test's reach (to the nearest domain bound) over the most its step can cover
  /// along any path (dt (|vx| + |vy| + |vz|)); and the steps its straight path takes to come
  /// within that reach (to leave the domain): never for a shot flying away from the target
  /// (steps_before_box, steps_in_domain). Relative slacks of 1e-9 cover the test's margin and
  /// roundings, and the roundings of the drifts it predicts (under 2^20 of them); a NaN gives 0.
  template <class Wall>
  double quiet_steps(const Wall& wall, std::size_t i) const {
    using std::abs;
    constexpr double never = std::numeric_limits<double>::infinity();
    const T dt = settings_.time_step;
    const T x = store_.position.x()[i], y = store_.position.y()[i], z = store_.position.z()[i];
    const T path = path_speed(store_, i);
    const T reach = store_.radius(i) + T(2) * dt * path;
    const Eigen::Vector3d step = (dt * Vector3(store_.velocity[i])).template cast<double>();
    T distance, scale = abs(x) + abs(y) + abs(z) + reach;
    double closing = never;  // a plane's: how much nearer each drift takes the shot
    if constexpr (std::is_same_v<Wall, Box<T>>) {
      distance = wall.gap(Vector3(x, y, z), T(0));
    } else {
      const auto [point, normal] = wall_frame(wall);
      const Vector3 d = Vector3(x, y, z) - point;
      distance = normal.dot(d);
      scale += d.cwiseAbs().sum();
      closing = -normal.template cast<double>().dot(step);
    }
    const DomainBounds domain = domain_bounds();
    const T bound = std::min({x - domain.lo[0], domain.hi[0] - x, y - domain.lo[1],
                              domain.hi[1] - y, z - domain.lo[2], domain.hi[2] - z});
    constexpr double slack = 1e-9, most = double(1 << 20);
    const double margin = slack * (double(scale) + std::abs(double(distance)));
    const double wall_room = double(distance) - double(reach) * (1 + slack) - margin;
    const double domain_room = double(bound) - margin;
    if (!(wall_room > 0) || !(domain_room > 0)) return 0;
    const double per_step = double(dt) * double(path) * (1 + slack);
    // Along the straight path: a Box's grown by the reach with its margin; a plane's room,
    // closed at `closing` a drift (never if it does not close).
    const Eigen::Vector3d p{double(x), double(y), double(z)};
    double wall_path = closing > 0 ? wall_room / closing : never;
    if constexpr (std::is_same_v<Wall, Box<T>>)
      wall_path = steps_before_box(wall, p, step, double(reach) * (1 + slack) + margin);
    const double domain_path = steps_in_domain(domain, p, step, margin);
    // (The path's steps lowered by the same relative slack: the drifts' roundings grow with
    // the distance flown.)
    const double steps = std::min(std::max(wall_room / per_step, wall_path * (1 - slack)),
                                  std::max(domain_room / per_step, domain_path * (1 - slack)));
    return steps < most ? std::floor(steps) : most;
  }

  /// quiet_steps' straight path for a shot at p that moves by `step` at each drift: the steps
  /// before it enters the box grown by `grow` along every axis (which holds every point that
  /// near the box), infinite if it never does, 0 if it is in that grown box now.
  static double steps_before_box(const Box<T>& box, const Eigen::Vector3d& p,
                                 const Eigen::Vector3d& step, double grow) {
    constexpr double never = std::numeric_limits<double>::infinity();
    const Eigen::Vector3d lo = box.min_corner().template cast<double>().array() - grow;
    const Eigen::Vector3d hi = box.max_corner().template cast<double>().array() + grow;
    double enter = 0, leave = never;  // the steps s >= 0 at which the path is in every slab
    for (int a = 0; a < 3; ++a) {
      if (step[a] == 0) {
        if (!(p[a] >= lo[a] && p[a] <= hi[a])) enter = never;  // never in this slab
        continue;
      }
      const double s0 = (lo[a] - p[a]) / step[a], s1 = (hi[a] - p[a]) / step[a];
      enter = std::max(enter, std::min(s0, s1));
      leave = std::min(leave, std::max(s0, s1));
    }
    return enter <= leave ? enter : never;
  }
  /// The steps before that path comes within `margin` of leaving the domain (DomainBounds).
  template <class Bounds>
  static double steps_in_domain(const Bounds& domain, const Eigen::Vector3d& p,
                                const Eigen::Vector3d& step, double margin) {
    double steps = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
      const double exit =
          step[a] > 0 ? double(domain.hi[a]) - margin : double(domain.lo[a]) + margin;
      if (step[a] != 0) steps = std::min(steps, (exit - p[a]) / step[a]);
    }
    return steps;
  }

  /// This step's shots near the target, ascending (target_contacts; for a mesh, near the Box
  /// that holds it).
  [[nodiscard]] std::span<const std::uint32_t> near_wall() const noexcept {
    return {near_wall_.data(), near_count_};
  }
  /// This step's due shots (find_due).
  [[nodiscard]] std::span<const std::uint32_t> due() const noexcept {
    return {due_.data(), due_count_};
  }
  /// Whether this step's due() lists every shot that is not quiet (list_near_wall).
  [[nodiscard]] bool quiet_ready() const noexcept {
    return due_step_ == steps_ && quiet_stamp_ == store_.changes();
  }

  /// Lists in due(), ascending, the shots whose quiet steps are over, when the wakes are valid
  /// (the particle set unchanged since they were set). The shots come in blocks of
  /// wake_block, each with a lower bound on its wakes (wake_block_min_, lowered by every write:
  /// set_wake): only the blocks whose bound is due are read, and a read block's bound becomes
  /// its least wake. In the paper's jet 1.4 of ~147 shots are due at a step on average and 1.9
  /// blocks are read (3000 shots, 90 deg; a block read holds a due shot now or did at the
  /// step before); reading every wake cost ~310 instructions a step, the blocks ~295
  /// (callgrind). Setting the bounds after list_near_wall's new wakes instead, or testing
  /// four bounds at a time, gained nothing.
  void find_due() {
    if (quiet_stamp_ != store_.changes()) return;
    const std::size_t n = store_.size(), blocks = wake_blocks(n);
    const double now = double(steps_);
    if (due_.size() < n + wake_block) due_.resize(n + wake_block);  // room for the writes below
    std::uint32_t* out = due_.data();
    double* bound = wake_block_min_.data();
    const double* wake = wake_.data();
    std::size_t count = 0;
    for (std::size_t b = 0; b < blocks; ++b) {
      if (!(bound[b] <= now)) continue;
      const std::size_t begin = b * wake_block, end = std::min(n, begin + wake_block);
      double least = std::numeric_limits<double>::infinity();
      for (std::size_t k = begin; k < end; ++k) {
        out[count] = std::uint32_t(k);
        count += wake[k] <= now;
        least = std::min(least, wake[k]);
      }
      bound[b] = least;
    }
    due_count_ = count;
    due_step_ = steps_;
  }
  /// Sets shot i's wake and lowers its block's bound to it.
  void set_wake(std::uint32_t i, double wake) {
    wake_[i] = wake;
    double& bound = wake_block_min_[i / wake_block];
    bound = std::min(bound, wake);
  }
  static constexpr std::size_t wake_block = 8;
  static constexpr std::size_t wake_blocks(std::size_t n) {
    return (n + wake_block - 1) / wake_block;
  }

  /// shots_to_check(): the due shots (ascending) and the ones this step's contacts pushed
  /// (each once, in the order met), merged.
  void list_checked_shots() {
    if (!quiet_ready()) return;
    pushed_.assign(forced_.begin(), forced_.end());
    std::sort(pushed_.begin(), pushed_.end());
    checked_.clear();
    const auto due_now = due();
    std::set_union(due_now.begin(), due_now.end(), pushed_.begin(), pushed_.end(),
                   std::back_inserter(checked_));
    checked_step_ = steps_;
  }

  /// A mesh target: every contact of each shot near the part, sampled by dt. The shots are
  /// listed as for the Box that holds the part (mesh_box_, list_near_wall, with its quiet
  /// shots); the mesh's own test (the gap to its bounding box) then picks the ones to look at,
  /// in the same ascending order as a pass over every shot.
  void target_contacts(const MeshTarget<T>& target) {
    const T dt = settings_.time_step;
    const std::size_t listed = list_near_wall(*mesh_box_);
    for (std::size_t k = 0; k < listed; ++k) {
      const std::uint32_t i = near_wall_[k];
      const T radius = store_.radius(i);
      const Vector3 centre = store_.position[i];
      if (target.gap(centre, radius) > T(2) * dt * store_.velocity[i].norm()) continue;
      mesh_contacts_.clear();
      target.append_contacts(centre, radius, mesh_contacts_);
      for (const WallContact<T>& contact : mesh_contacts_)
        apply_target_contact(i, contact, contact.feature);
    }
  }

  /// Force, torque and episode of one shot-target contact (touching).
  void apply_target_contact(std::size_t i, const WallContact<T>& contact, std::uint64_t feature) {
    const T dt = settings_.time_step;
    const T radius = store_.radius(i);
    note_overlap(contact.overlap / radius, store_.id(i));
    const Vector3& normal = contact.normal;
    const T arm = radius - contact.overlap / 2;
    const Vector3 w = store_.angular_velocity[i];
    const Vector3 v_centre = store_.velocity[i];
    const Vector3 v_rel = v_centre - (arm * w).cross(normal);
    auto [it, started] = target_.try_emplace(TargetKey{store_.id(i), feature});
    TargetEpisode& e = it->second;
    if (started) start_target_episode(e, i, v_centre, contact);
    const auto f =
        law_.evaluate(e.coefficients, kinematics(contact.overlap, normal, v_rel), e.history, dt);
    const Vector3 force(f.total.x, f.total.y, f.total.z);
    const Vector3 ft(f.tangential.x, f.tangential.y, f.tangential.z);
    const Vector3 torque = -arm * normal.cross(ft);
    store_.force[i] += force;
    store_.torque[i] += torque;
    mark_forced(std::uint32_t(i));
    e.peak_normal_force = std::max(e.peak_normal_force, T(f.normal_force));
    e.last_step = steps_;
    ++e.steps_in_contact;
    e.index_i = std::uint32_t(i);
    e.id_i = store_.id(i);
    e.force_i = force;
    e.torque_i = torque;
  }

  void start_target_episode(TargetEpisode& e, std::size_t i, const Vector3& v,
                            const WallContact<T>& contact) {
    e.extra.impact = describe_impact(i, v, contact, time_);
    e.extra.kinetic_energy = store_.kinetic_energy(i);
    const TargetImpact<T>& r = e.extra.impact;
    e.coefficients = law_.coefficients(target_pair(i), double(r.normal_restitution),
                                       double(r.tangential_restitution),
                                       double(settings_.shot_target_friction), 0);
  }

  /// A Box that holds a mesh target: its bounding box grown by a relative 1e-9 of its size and
  /// place (64 eps for float), so that a flat part makes a box too. A point's gap to it is at
  /// most its gap to the mesh's bounding box, so what list_near_wall and quiet_steps find far
  /// from it the mesh's own test finds far too.
  static Box<T> enclosing_box(const TriangleMesh<T>& mesh) {
    const Vector3 lo = mesh.min_corner(), hi = mesh.max_corner();
    const T scale = (hi - lo).maxCoeff() + lo.cwiseAbs().maxCoeff() + hi.cwiseAbs().maxCoeff();
    const T relative = std::max(T(1e-9), T(64) * std::numeric_limits<T>::epsilon());
    const T grow = std::max(relative * scale, std::numeric_limits<T>::min());
    return Box<T>(Vector3(lo.array() - grow), Vector3(hi.array() + grow));
  }

  PairProperties<T> target_pair(std::size_t i) const {
    return sphere_wall(settings_.shot_material, store_.radius(i), store_.mass(i),
                       settings_.target_material);
  }

  /// Whether impacts are counted at their spots (with a model that needs_spot_count): always,
  /// unless the model says at run time that it reads no count and the records want none.
  bool spots_wanted() const {
    if constexpr (requires { restitution_.reads_spot_count(); })
      return settings_.record_spot_counts || bool(restitution_.reads_spot_count());
    else
      return true;
  }
  /// The impact as it starts: kinematics, spot count (recorded now) and the CoR it gets.
  TargetImpact<T> describe_impact(std::size_t i, const Vector3& v, const WallContact<T>& contact,
                                  T time) {
    TargetImpact<T> r;
    r.shot_id = store_.id(i);
    r.time = time;
    r.point = contact.point;
    r.velocity = v;
    r.impact_speed = v.norm();
    r.normal_speed = -v.dot(contact.normal);
    r.tangential_speed = (v + r.normal_speed * contact.normal).norm();
    // atan2 keeps the angle exact at 90 degrees; a shot pressed on without approach gets <= 0.
    r.impact_angle = T(std::atan2(double(r.normal_speed), double(r.tangential_speed)) * 180.0 /
                       std::numbers::pi);
    ImpactInfo<T> info;
    info.impact_speed = r.impact_speed;
    info.impact_angle = r.impact_angle;
    if constexpr (counts_spots)
      if (spots_wanted())
        info.spot_count =
            std::uint32_t(spots_.count_and_record(settings_.spot_coordinates(r.point)));
    r.spot_count = info.spot_count;
    r.normal_restitution = restitution_.normal(info);
    r.tangential_restitution = restitution_.tangential(info);
    return r;
  }


  // ---- multi-rate stepping (integrate/multi_rate.hpp) --------------------------------------

  /// One macro step: sort the shots into free (ballistic store) and active (particle store),
  /// fly the free ones in one exact step, step the active ones finely, then remove the free
  /// shots that left the domain and add the shots emitted meanwhile as free ones.
  void macro_step() {
    const int substeps = settings_.multi_rate.substeps;
    const T dt = settings_.time_step;
    const T h = T(substeps) * dt;
    take_emitted(time_ + h);
    const T v_cap = sort_active(h);
    fly_ballistically(ballistic_, h);
    const std::uint64_t end = steps_ + std::uint64_t(substeps);
    while (steps_ < end) {
      if (store_.empty() && target_.empty() && resolved_.empty() && open_shot_contacts() == 0 &&
          pending_.empty()) {
        steps_ = end;  // nobody needs the fine step
        time_ = start_time_ + T(steps_) * dt;
        break;
      }
      if (settings_.multi_rate.ballistic_jumps)
        if (const std::uint64_t jump = ballistic_jump_steps(end - steps_); jump >= 2) {
          fly_active_ballistically(jump);
          continue;
        }
      fine_step(false);
    }
    check_speed_cap(v_cap);
    remove_outside(ballistic_);
    particle_steps_ += std::uint64_t(substeps) * ballistic_.size();
    if (store_.empty()) std::apply([&](auto&... o) { (notify_step(o), ...); }, observers_);
  }

  /// Up to this many active shots a ballistic jump is tested (every pair among them is).
  static constexpr std::size_t ballistic_jump_shot_limit = 32;

  /// Fine steps the active shots may fly ballistically from now, at most `most`: none while a
  /// sampled contact is open or a shot waits to enter, else up to two steps before the earliest
  /// time any of them could touch the target or another of them (integrate/multi_rate.hpp).
  /// A shot on a resolved contact's trajectory (its samples, not a ballistic path) stays within
  /// a ball about where it is now until its samples run out, which also caps the jump: the
  /// others' terms with it are their touch with that ball. A shot emitted during the jump
  /// enters at its end (fly_active_ballistically), where its free flight from the emission
  /// puts it, as it would at the end of the step of its emission: its terms are those of its
  /// free path, from now (before its emission, the path's extension back: a stricter test).
  ///
  /// The shot or pair whose touch ruled the last jump out is tested first (while the particle
  /// set is the same): it usually rules the next one out alone, and any one term that does
  /// decides the answer (0), so the answer is the one a test of all of them gives.
  std::uint64_t ballistic_jump_steps(std::uint64_t most) const {
    const std::size_t n = store_.size(), m = pending_.size();
    if (n + m > ballistic_jump_shot_limit || !target_.empty() || open_shot_contacts() != 0)
      return 0;
    const T dt = settings_.time_step;
    // travel[i]: for a shot on a resolved trajectory, a bound on its distance from where it
    // is now over the steps of the jump; negative for a ballistic shot.
    std::array<T, ballistic_jump_shot_limit> travel;
    travel.fill(T(-1));
    for (const auto& [id, c] : resolved_) {
      const std::size_t i = store_.index_of(id);
      if (i >= n) continue;  // (not in the store: follow_resolved_contacts skips it too)
      if (c.next >= c.samples.size()) return 0;  // released at the next step
      most = std::min<std::uint64_t>(most, c.samples.size() - c.next);
      const Vector3 x = store_.position[i];
      T farthest = T(0), fastest = Vector3(store_.velocity[i]).norm();
      for (std::size_t k = c.next; k < c.samples.size(); ++k) {
        farthest = std::max(farthest, (c.samples[k].position - x).norm());
        fastest = std::max(fastest, c.samples[k].velocity.norm());
      }
      // Between two samples the path stays within a step's travel of them (doubled).
      travel[i] = farthest + T(2) * fastest * dt;
    }
    if (most < 2) return 0;
    // A pending shot past its emission time waits for room at the emission point (try_enter):
    // it is tried at every fine step.
    for (const PendingShot& p : pending_)
      if (!(p.emission_time > time_)) return 0;
    T horizon = std::numeric_limits<T>::infinity();  // s from now
    // Whether the horizon found so far rules a jump out, by the test at the end: it only
    // shrinks, so the shots and pairs not yet looked at cannot change the answer (0).
    const auto whole_steps = [&] { return std::floor(horizon / dt) - T(2); };  // (or fewer)
    const auto ruled_out = [&] { return !(whole_steps() >= T(2)); };
    const T g = settings_.gravity.norm();
    const T margin_fraction = settings_.multi_rate.gap_margin_fraction_of_radius;
    // The earliest time a shot at x with velocity v could touch the target (in contact with it
    // on a resolved trajectory, travel >= 0: never another touch until its samples run out).
    const auto target_term_of = [&](const Vector3& x, const Vector3& v, T radius, T travel) {
      if (travel >= T(0)) return std::numeric_limits<T>::infinity();
      return std::visit(
          [&](const auto& wall) {
            using Wall = std::decay_t<decltype(wall)>;
            const T margin = margin_fraction * radius;
            if constexpr (std::is_same_v<Wall, Plane<T>> || std::is_same_v<Wall, Box<T>>) {
              // The distance along a straight path to a convex body stays above its tangent;
              // gravity bends the path by g t^2 / 2 at most.
              const WallContact<T> c = wall.contact(x, radius);
              return time_to_close(-c.overlap, -v.dot(c.normal), g, margin);
            } else {
              return time_to_close(wall_gap(wall, x, radius), v.norm(), g, margin);
            }
          },
          settings_.target);
    };
    // The earliest time two shots could touch. With one on a resolved trajectory, the
    // other's path (gravity bending it by at most g H^2 / 2 over the jump's H) against the
    // first one's ball; with both, their balls (no relative motion: they overlap now or never).
    const T bend = T(0.5) * g * (T(most) * dt) * (T(most) * dt);
    const auto pair_term_of = [&](const Vector3& xi, const Vector3& vi, T ri, T travel_i,
                                  const Vector3& xj, const Vector3& vj, T rj, T travel_j) {
      const T reach = ri + rj;
      const Vector3 dx = xi - xj;
      if (travel_i < T(0) && travel_j < T(0))
        return touch_time(dx, Vector3(vi - vj), reach, margin_fraction * reach);
      const Vector3 dv = travel_i < T(0)   ? vi
                         : travel_j < T(0) ? Vector3(-vj)
                                           : Vector3::Zero();
      const T balls = std::max(travel_i, T(0)) + std::max(travel_j, T(0)) + bend;
      return touch_time(dx, dv, reach + balls, margin_fraction * reach);
    };
    const auto target_term = [&](std::size_t i) {
      return target_term_of(store_.position[i], store_.velocity[i], store_.radius(i), travel[i]);
    };
    const auto pair_term = [&](std::size_t i, std::size_t j) {
      return pair_term_of(store_.position[i], store_.velocity[i], store_.radius(i), travel[i],
                          store_.position[j], store_.velocity[j], store_.radius(j), travel[j]);
    };
    JumpCulprit& culprit = jump_culprit_;
    if (culprit.stamp == store_.changes() && culprit.i < n && culprit.j < n) {
      horizon = std::min(horizon, culprit.i == culprit.j ? target_term(culprit.i)
                                                         : pair_term(culprit.i, culprit.j));
      if (ruled_out()) return 0;
    }
    culprit.stamp = no_culprit;
    const auto blame = [&](std::size_t i, std::size_t j) {
      culprit = {store_.changes(), std::uint32_t(i), std::uint32_t(j)};
    };
    for (std::size_t i = 0; i < n; ++i) {
      horizon = std::min(horizon, target_term(i));
      if (ruled_out()) {
        blame(i, i);
        return 0;
      }
    }
    if constexpr (has_shot_shot)
      for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = i + 1; j < n; ++j) {
          horizon = std::min(horizon, pair_term(i, j));
          if (ruled_out()) {
            blame(i, j);
            return 0;
          }
        }
    // The pending shots' free paths, from now: against the target, the particle store's
    // shots and each other.
    for (std::size_t q = 0; q < m; ++q) {
      const ParticleInit<T> p = pending_[q].at(time_, settings_.gravity);
      horizon = std::min(horizon, target_term_of(p.position, p.velocity, p.radius, T(-1)));
      if constexpr (has_shot_shot) {
        for (std::size_t i = 0; i < n; ++i)
          horizon = std::min(horizon, pair_term_of(p.position, p.velocity, p.radius, T(-1),
                                                   store_.position[i], store_.velocity[i],
                                                   store_.radius(i), travel[i]));
        for (std::size_t r = q + 1; r < m; ++r) {
          const ParticleInit<T> o = pending_[r].at(time_, settings_.gravity);
          horizon = std::min(horizon, pair_term_of(p.position, p.velocity, p.radius, T(-1),
                                                   o.position, o.velocity, o.radius, T(-1)));
        }
      }
      if (ruled_out()) return 0;
    }
    const T steps = whole_steps();
    return steps < T(most) ? std::uint64_t(steps) : most;
  }

  /// ballistic_jump_steps' last culprit: shot i (j == i) or the pair (i, j), indices of the
  /// particle store when its changes() was `stamp`. Any shot or pair of the store is one of
  /// the terms, so even a stale hint cannot change an answer; the stamp keeps it apt.
  struct JumpCulprit {
    std::uint64_t stamp;
    std::uint32_t i, j;
  };
  static constexpr std::uint64_t no_culprit = std::numeric_limits<std::uint64_t>::max();
  mutable JumpCulprit jump_culprit_{no_culprit, 0, 0};  // a hint: never changes an answer

  /// The ballistic jump: every active shot flies k fine steps in one exact ballistic step (no
  /// sampled contact is open, so the last evaluation's force on each was its weight, and its
  /// torque zero), except that a shot on a resolved contact's trajectory takes its k-th sample
  /// (ballistic_jump_steps kept k within its samples); the shots emitted meanwhile enter;
  /// observers see the state after it, as after a step.
  void fly_active_ballistically(std::uint64_t k) {
    const T dt = settings_.time_step;
    fly_ballistically(store_, T(k) * dt);
    quiet_stamp_ = no_forced_list;  // k steps in one: the wakes are set again at the next step
    forget_speed_bound();
    steps_ += k;
    time_ = start_time_ + T(steps_) * dt;
    follow_resolved_contacts(std::size_t(k));
    particle_steps_ += k * store_.size();
    enter_pending();
    remove_outside(store_);
    std::apply([&](auto&... o) { (notify_step(o), ...); }, observers_);
  }

  /// Every shot of s (the ballistic store, or the particle store in a jump) in one exact free
  /// flight of h; the work of gravity goes to the energy ledger.
  void fly_ballistically(ParticleStore<T>& s, T h) {
    if (!has_gravity_) {
      // What ballistic_advance gives with g = 0, x += h v (its added zeros change no value, at
      // most the sign of a zero velocity component; the work is zero), in one vectorised pass
      // (the six arrays do not overlap; the pragma spares the compiler's overlap tests).
      T *x = s.position.x(), *y = s.position.y(), *z = s.position.z();
      const T *vx = s.velocity.x(), *vy = s.velocity.y(), *vz = s.velocity.z();
      const std::size_t n = s.size();
#if defined(__clang__)
#pragma clang loop vectorize(assume_safety)
#elif defined(__GNUC__)
#pragma GCC ivdep
#endif
      for (std::size_t i = 0; i < n; ++i) drift_shot(x, y, z, vx, vy, vz, i, h);
      return;
    }
    for (std::size_t i = 0; i < s.size(); ++i) {
      Vector3 x = s.position[i], v = s.velocity[i];
      energy_.gravity_work += s.mass(i) * ballistic_advance(x, v, settings_.gravity, h);
      s.position.set(i, x);
      s.velocity.set(i, v);
    }
  }

  /// A shot the emitter handed out that has not entered yet.
  struct PendingShot {
    ParticleInit<T> init;  ///< state at time `state_time`
    T state_time;
    T emission_time;       ///< it enters at the end of the step containing this time
    id_type id;

    [[nodiscard]] ParticleInit<T> at(T time, const Vector3& gravity) const {
      ParticleInit<T> p = init;
      ballistic_advance(p.position, p.velocity, gravity, time - state_time);
      return p;
    }
  };

  /// Takes the shots the emitter emits until `until` (with multi-rate stepping: the coming
  /// macro step's end); they enter the particle store in enter_pending.
  void take_emitted(T until) {
    emitter_.emit_until(until, [&](const ParticleInit<T>& p, T emission_time) {
      if (shots_emitted_ >= settings_.shot_limit) return;
      ++shots_emitted_;
      pending_.push_back({p, until, emission_time, next_shot_id_++});
    });
  }

  /// Adds the pending shots emitted by now, each where free flight from its emission puts it.
  /// A shot that would overlap a shot already there (one flying back to the nozzle) waits at
  /// its emission point and enters the first step it is clear, as a DEM factory places
  /// particles without overlap; deferred_emissions() counts the waits.
  void enter_pending() {
    std::size_t kept = 0;
    for (std::size_t k = 0; k < pending_.size(); ++k) {
      PendingShot& p = pending_[k];
      if (p.emission_time > time_ || !try_enter(p)) pending_[kept++] = p;
    }
    pending_.resize(kept);
  }

  bool try_enter(PendingShot& p) {
    const ParticleInit<T> now = p.at(time_, settings_.gravity);
    for (std::size_t j = 0; j < store_.size(); ++j) {
      const T reach = now.radius + store_.radius(j);
      if ((now.position - Vector3(store_.position[j])).squaredNorm() < reach * reach) {
        p.init = p.at(p.emission_time, settings_.gravity);  // back to its emission point
        p.state_time = p.emission_time = time_;
        ++deferred_emissions_;
        return false;
      }
    }
    const std::size_t i = store_.size();
    add_to_store(now, p.id);
    store_.force.set(i, store_.mass(i) * settings_.gravity);  // as an evaluation would give
    energy_.emitted += store_.kinetic_energy(i);
    return true;
  }

  /// Moves shots between the stores for the coming macro step of length h (see the header of
  /// integrate/multi_rate.hpp); returns v_cap.
  T sort_active(T h) {
    const std::size_t na = store_.size(), n = na + ballistic_.size();
    const MultiRate<T>& mr = settings_.multi_rate;
    const T g = settings_.gravity.norm();
    // Unified index u: [0, na) the particle store, [na, n) the ballistic store, as plain
    // arrays (the passes below then run without asking which store a shot is in).
    flight_.fill(store_, ballistic_);
    const T* radius = flight_.radius.data();
    T v_max = T(0);
    speed_.resize(n);
    {  // |v| of every shot, in xsimd batches (a loop of std::sqrt stays scalar: errno)
      const T *vx = flight_.v[0].data(), *vy = flight_.v[1].data(), *vz = flight_.v[2].data();
      detail::fill_in_batches(speed_.data(), n, [&]<class S>(std::size_t u) {
        using std::sqrt;
        const S x = load_lanes<S>(vx, u), y = load_lanes<S>(vy, u), z = load_lanes<S>(vz, u);
        return sqrt(x * x + y * y + z * z);
      });
    }
    for (std::size_t u = 0; u < n; ++u) v_max = std::max(v_max, speed_[u]);
    for (const PendingShot& p : pending_) v_max = std::max(v_max, p.init.velocity.norm());
    v_max = std::max(v_max, contact_speed_bound(h));
    const T v_cap = mr.speed_margin * v_max;
    own_reach_.resize(n);
    cap_reach_.resize(n);
    for (std::size_t u = 0; u < n; ++u) {
      const T margin = mr.gap_margin_fraction_of_radius * radius[u];
      own_reach_[u] = reach_bound(speed_[u], g, h, margin);
      cap_reach_[u] = reach_bound(v_cap, g, h, margin);
    }
    active_.assign(n + 8, 0);  // (activate_close_pairs reads it by 8)
    // Open contacts keep their shots active (index_of gives na for a shot no longer here).
    const auto keep = [&](id_type id) {
      if (const std::size_t i = store_.index_of(id); i < na) active_[i] = 1;
    };
    for (const auto& [key, e] : target_) keep(key.lo);
    for (const auto& [id, c] : resolved_) keep(id);
    if constexpr (has_shot_shot)
      for (const auto& [key, e] : shot_) {
        keep(key.lo);
        keep(key.hi);
      }
    // Within reach of a shot emitted during the macro step: its path from the emission
    // point to where it is at the step's end.
    const T end = time_ + h;
    for (const PendingShot& p : pending_) {
      const Vector3 a = p.at(std::max(p.emission_time, time_), settings_.gravity).position;
      const Vector3 b = p.at(end, settings_.gravity).position;
      const T slack = p.init.radius + T(0.5) * g * h * h;
      const T *x = flight_.x[0].data(), *y = flight_.x[1].data(), *z = flight_.x[2].data();
      detail::scan_in_batches<T>(
          std::size_t(0), n,
          [&]<class S>(std::size_t u) {
            const auto load = [u](const T* q) { return load_lanes<S>(q, u); };
            const S gap = segment_distance(load(x), load(y), load(z), a, b) - load(radius) - slack;
            return !(gap > load(own_reach_.data()));  // NaN: active
          },
          [&](std::size_t u, bool near) { active_[u] |= near; });
    }
    // Within reach of the target. An analytic wall's test is cheap beside a mispredicted skip
    // of the shots already active, so every shot takes it; a mesh's is not.
    std::visit(
        [&](const auto& wall) {
          using Wall = std::decay_t<decltype(wall)>;
          constexpr bool analytic = !std::is_same_v<Wall, MeshTarget<T>>;
          if constexpr (std::is_same_v<Wall, Box<T>>) {
            // Box::gap in xsimd batches (its square root is most of the test's cost).
            wall_gap_.resize(n);
            const T *x = flight_.x[0].data(), *y = flight_.x[1].data(), *z = flight_.x[2].data();
            detail::fill_in_batches(wall_gap_.data(), n, [&]<class S>(std::size_t u) {
              return wall.template gap_of<S>(load_lanes<S>(x, u), load_lanes<S>(y, u),
                                             load_lanes<S>(z, u), load_lanes<S>(radius, u));
            });
            for (std::size_t u = 0; u < n; ++u)
              active_[u] |= !(wall_gap_[u] > own_reach_[u]);  // NaN: active
            return;
          }
          for (std::size_t u = 0; u < n; ++u) {
            if constexpr (!analytic)
              if (active_[u]) continue;
            const T gap = wall_gap(wall, flight_.position(u), radius[u]);
            active_[u] |= !(gap > own_reach_[u]);  // NaN: active, the guards see it
          }
        },
        settings_.target);
    if constexpr (has_shot_shot) activate_close_pairs(na, n, h);
    // Moves: free shots out of the particle store, active ones into it.
    std::vector<ParticleInit<T>>& moving = moving_;
    moving_ids_.clear();
    moving.clear();
    for (std::size_t u = n; u-- > na;)
      if (active_[u]) {
        moving.push_back(ballistic_.init_of(u - na));
        moving_ids_.push_back(ballistic_.id(u - na));
        remove_from_ballistic(u - na);
      }
    for (std::size_t i = na; i-- > 0;)
      if (!active_[i]) {
        ballistic_.add(store_.init_of(i), store_.id(i));
        if constexpr (has_shot_shot) free_wake_.push_back(freed_wake_[i]);
        remove_from_store(i);
      }
    for (std::size_t k = 0; k < moving.size(); ++k) {
      const std::size_t i = store_.size();
      add_to_store(moving[k], moving_ids_[k]);
      store_.force.set(i, store_.mass(i) * settings_.gravity);  // the last evaluation's force
    }
    // Indices changed: the open contacts' energy shares (kick) need the new ones.
    for (auto& [id, e] : target_) e.index_i = std::uint32_t(store_.index_of(e.id_i));
    if constexpr (has_shot_shot)
      for (auto& [key, e] : shot_) {
        e.index_i = std::uint32_t(store_.index_of(e.id_i));
        e.index_j = std::uint32_t(store_.index_of(e.id_j));
      }
    return v_cap;
  }

  /// The fastest any shot in an open contact can move within the coming macro step of length h
  /// (m/s), however the contact plays out: a contact taken in the middle gives a shot more
  /// speed than any shot has now (a struck shot gains what its striker, slowed already, loses
  /// still). The shots linked by open sampled contacts (shot-target and shot-shot episodes)
  /// share at most the kinetic energy their episodes began with (the contacts dissipate and
  /// the target is at rest), so each moves at most at sqrt(2 E / m) with E that sum and m
  /// the least mass among them, plus g h; a resolved contact's shot, at most at the fastest
  /// of its samples to come and its release, plus g h.
  T contact_speed_bound(T h) {
    const T g = settings_.gravity.norm();
    T bound = T(0);
    for (const auto& [id, c] : resolved_) {
      T fastest = c.after.velocity.norm();
      for (std::size_t k = c.next; k < c.samples.size(); ++k)
        fastest = std::max(fastest, c.samples[k].velocity.norm());
      bound = std::max(bound, fastest + g * h);
    }
    if (target_.empty() && open_shot_contacts() == 0) return bound;
    // Linked shots (union-find over the particle store's indices, roots carrying the sums).
    const std::size_t na = store_.size();
    link_root_.resize(na);
    link_energy_.assign(na, T(0));
    link_mass_.assign(na, std::numeric_limits<T>::infinity());
    for (std::size_t i = 0; i < na; ++i) link_root_[i] = std::uint32_t(i);
    const auto root = [&](std::uint32_t i) {
      while (link_root_[i] != i) i = link_root_[i] = link_root_[link_root_[i]];
      return i;
    };
    const auto add = [&](std::size_t i, T energy) {
      const std::uint32_t r = root(std::uint32_t(i));
      link_energy_[r] += energy;
      link_mass_[r] = std::min(link_mass_[r], store_.mass(i));
    };
    std::vector<std::uint32_t>& linked = linked_shots_;
    linked.clear();
    for (const auto& [key, e] : target_)
      if (const std::size_t i = store_.index_of(key.lo); i < na) {
        add(i, e.extra.kinetic_energy);
        linked.push_back(std::uint32_t(i));
      }
    if constexpr (has_shot_shot)
      for (const auto& [key, e] : shot_) {
        const std::size_t i = store_.index_of(key.lo), j = store_.index_of(key.hi);
        if (i >= na || j >= na) continue;
        const std::uint32_t ri = root(std::uint32_t(i)), rj = root(std::uint32_t(j));
        if (ri != rj) {  // merge j's set into i's
          link_root_[rj] = ri;
          link_energy_[ri] += link_energy_[rj];
          link_mass_[ri] = std::min(link_mass_[ri], link_mass_[rj]);
        }
        add(i, e.extra.kinetic_energy);
        add(j, T(0));
        linked.push_back(std::uint32_t(i));
      }
    for (const std::uint32_t i : linked) {
      const std::uint32_t r = root(i);
      bound = std::max(bound, std::sqrt(T(2) * link_energy_[r] / link_mass_[r]) + g * h);
    }
    return bound;
  }

  /// Marks both shots of every pair that could touch within the macro step, closed over
  /// chains: the least set that holds sort_active's marks and is closed under two rules (so the
  /// order in which pairs are met does not change it):
  ///   one shot active: their gap is within the active one's widest bound (cap_reach_) plus
  ///     the other's own bound;
  ///   both free: their relative motion is exactly linear (gravity cancels), and its path
  ///     closes the gap within h, margins taken off.
  /// The first rule is tested from every active shot, the second only from the shots that
  /// were active in the last macro step and from the free shots whose certificate is due
  /// (free_wake_, at most the time of that pair's touch by the second rule, for every other
  /// free shot, as long as both fly free; set by a scan of the free shots whenever a shot turns
  /// free or its certificate comes due). Free shots ahead of and behind each other in a jet fly
  /// side by side: few certificates come due. The candidates of a shot's tests are the shots
  /// within both widest bounds, from a scan of all in xsimd batches. With more than
  /// certificate_active_limit shots active in the last macro step (a dense jet: mass flow x10
  /// holds ~550 of ~1440) those scans would cost O(n^2), and a sweep of all pairs takes over
  /// (activate_close_pairs_by_sweep). Reads flight_ (sort_active); sets the certificates of the
  /// ballistic store's shots, and of those about to join it in freed_wake_.
  void activate_close_pairs(std::size_t na, std::size_t n, T h) {
    constexpr T infinity = std::numeric_limits<T>::infinity();
    freed_wake_.assign(na, infinity);
    if (n < 2) return;
    if (na > certificate_active_limit) {
      activate_close_pairs_by_sweep(n, h);
      // It sets no certificates: the shots it frees are due at the next macro step. The shots
      // free before keep theirs, which still bound their touch with every shot free then; the
      // freed shots' scans will bound the rest.
      freed_wake_.assign(na, -infinity);
      return;
    }
    const T* radius = flight_.radius.data();
    const T *x = flight_.x[0].data(), *y = flight_.x[1].data(), *z = flight_.x[2].data();
    const T* cap = cap_reach_.data();
    const T* own = own_reach_.data();
    widest_.resize(n);
    for (std::size_t u = 0; u < n; ++u) widest_[u] = radius[u] + cap[u];
    // The shots within both widest bounds of u, u itself among them (as rounded, with slack,
    // so that no pair the rules below keep is lost).
    if (candidates_of_.size() < n + 8) candidates_of_.resize(n + 8);
    const auto candidates = [&](std::uint32_t u) {
      const T xp = x[u], yp = y[u], zp = z[u], wp = widest_[u];
      const T* wide = widest_.data();
      const auto within = [&]<class S>(std::uint32_t w) {
        return within_prefilter<S>(x, y, z, wide, w, xp, yp, zp, wp);
      };
      std::uint32_t* out = candidates_of_.data();
      std::size_t count = 0;
      detail::scan_in_batches<T>(std::uint32_t(0), std::uint32_t(n), within,
                                 [&](std::uint32_t w, bool near) {
                                   out[count] = w;
                                   count += near;
                                 });
      return std::span<const std::uint32_t>(out, count);
    };
    const auto gap_of = [&](std::uint32_t u, std::uint32_t w) {
      return (flight_.position(u) - flight_.position(w)).norm() - radius[u] - radius[w];
    };
    const auto free_touch = [&](std::uint32_t u, std::uint32_t w) {
      const Vector3 dx = flight_.position(u) - flight_.position(w);
      if (dx.norm() - radius[u] - radius[w] > cap[u] + cap[w]) return false;
      const Vector3 dv = flight_.velocity(u) - flight_.velocity(w);
      const T margin = own[u] - speed_[u] * h + own[w] - speed_[w] * h;
      return !(closest_approach(dx, dv, h) - radius[u] - radius[w] - margin > T(0));
    };
    const auto activate = [&](std::uint32_t u) {
      active_[u] = 1;
      newly_active_.push_back(u);
    };
    // The shots active so far, then the ones to test by the second rule (branch-free passes).
    newly_active_.resize(n + 8);
    std::size_t count = 0;
    for (std::uint32_t u = 0; u < n; u += 8) {  // (active_ has room for 8 more)
      std::uint64_t word;
      std::memcpy(&word, active_.data() + u, sizeof word);
      if (word == 0) continue;
      for (std::uint32_t k = u; k < u + 8; ++k) {
        newly_active_[count] = k;
        count += active_[k];
      }
    }
    newly_active_.resize(count);
    const T due_by = time_ + h * (T(1) + T(1e-9));
    to_scan_.resize(n);
    for (std::uint32_t u = 0; u < na; ++u) to_scan_[u] = u;
    count = na;
    const T* wake = free_wake_.data();
    detail::scan_in_batches<T>(
        std::uint32_t(0), std::uint32_t(n - na),
        [&]<class S>(std::uint32_t k) {
          return !(load_lanes<S>(wake, k) > S(due_by));
        },
        [&](std::uint32_t k, bool due) {
          to_scan_[count] = std::uint32_t(na) + k;
          count += due;
        });
    to_scan_.resize(count);
    // The second rule. A pair one of whose shots is active by now is left to the first.
    for (const std::uint32_t u : to_scan_) {
      if (active_[u]) continue;
      for (const std::uint32_t w : candidates(u)) {
        if (w == u || active_[w] || !free_touch(u, w)) continue;
        activate(u);
        activate(w);
        break;
      }
    }
    // The first rule, from every active shot, the ones it marks included.
    for (std::size_t k = 0; k < newly_active_.size(); ++k) {
      const std::uint32_t a = newly_active_[k];
      for (const std::uint32_t w : candidates(a))
        if (!active_[w] && !(gap_of(a, w) > cap[a] + own[w])) activate(w);
    }
    // Certificates of the scanned shots that fly free from now.
    free_flag_.resize(n);
    margin_part_.resize(n);
    for (std::size_t u = 0; u < n; ++u) {
      free_flag_[u] = T(1 - active_[u]);
      margin_part_[u] = radius[u] + own[u] - speed_[u] * h;
    }
    for (const std::uint32_t u : to_scan_) {
      if (active_[u]) continue;
      const T wake = time_ + free_touch_time(u, n);
      if (u < na) freed_wake_[u] = wake;
      else free_wake_[u - na] = wake;
    }
  }

  /// activate_close_pairs' rules where many shots are active (a dense jet), whose scans of all
  /// shots from each would cost O(n^2): every pair within both widest bounds (cap_reach_), from
  /// a sweep along the axis the shots spread most, then the exact rules, closed over chains.
  /// Reads flight_ (sort_active).
  void activate_close_pairs_by_sweep(std::size_t n, T h) {
    const T* radius = flight_.radius.data();
    Vector3 sum = Vector3::Zero(), sum2 = Vector3::Zero();
    for (std::size_t u = 0; u < n; ++u) {
      const Vector3 p = flight_.position(u);
      sum += p;
      sum2 += p.cwiseAbs2();
    }
    // Slabs across the axis of largest variance (a jet's own axis), a quarter of twice the
    // widest reach thick, filled by counting sort; each shot is tested against the later ones
    // in its slab and those in the next four, in xsimd batches (thinner slabs, fewer shots
    // tested in vain: 1.125 twice-reaches on average instead of 1.5 for one slab).
    const Vector3 variance = sum2 - sum.cwiseAbs2() / T(n);
    int axis = 0;
    variance.maxCoeff(&axis);
    const T* along = flight_.x[axis].data();
    T widest = T(0);
    T lo = std::numeric_limits<T>::infinity(), hi = -lo;
    for (std::size_t u = 0; u < n; ++u) {
      widest = std::max(widest, radius[u] + cap_reach_[u]);
      lo = std::min(lo, along[u]), hi = std::max(hi, along[u]);
    }
    // A pair the prefilter keeps is at most 2 * widest * prefilter_slack apart along the axis;
    // slabs 64 eps thicker than a quarter of that put it at most four slabs apart however the
    // products round. No more than ~8 slabs per shot (thicker slabs only add candidates).
    constexpr std::uint32_t reach_slabs = 4;
    const T eps = std::numeric_limits<T>::epsilon();
    T width = T(2) * widest * prefilter_slack * (T(1) + T(64) * eps) / T(reach_slabs);
    const T max_slabs = T(8 * n + 64);
    if ((hi - lo) / width + T(1) > max_slabs)
      width = std::max(width, (hi - lo) / (max_slabs - T(1)));
    const T inverse_width = T(1) / width;
    const T top = (hi - lo) * inverse_width;  // (NaN if a position or a reach is not finite)
    const std::uint32_t slabs = top < max_slabs - T(1) ? std::uint32_t(top) + 1
                                                       : std::uint32_t(max_slabs);
    cell_of_.resize(n);
    for (std::size_t u = 0; u < n; ++u) {
      const T t = (along[u] - lo) * inverse_width;  // (a NaN goes to slab 0)
      cell_of_[u] = t >= T(1) ? (t < T(slabs - 1) ? std::uint32_t(t) : slabs - 1) : 0;
    }
    // Counting sort: counts, their running sums (the end of each slab), then the shots placed
    // from the last one down, which leaves each slab's start and its shots in ascending order.
    cell_start_.assign(std::size_t(slabs) + 1, 0);
    for (std::size_t u = 0; u < n; ++u) ++cell_start_[cell_of_[u]];
    for (std::size_t k = 1; k < slabs; ++k) cell_start_[k] += cell_start_[k - 1];
    cell_start_[slabs] = std::uint32_t(n);
    cell_members_.resize(n);
    for (std::size_t u = n; u-- > 0;) cell_members_[--cell_start_[cell_of_[u]]] = std::uint32_t(u);
    // The shots in slab order, as plain arrays: the scan below reads them in batches.
    for (auto& c : sorted_) c.resize(n);
    for (std::size_t x = 0; x < n; ++x) {
      const std::uint32_t u = cell_members_[x];
      for (int c = 0; c < 3; ++c) sorted_[c][x] = flight_.x[c][u];
      sorted_[3][x] = radius[u] + cap_reach_[u];
    }
    close_pairs_.clear();
    // The exact test of a pair that passed the prefilter (as rounded, with slack, so no pair
    // the exact test keeps is lost).
    const auto test = [&](std::uint32_t u, std::uint32_t w) {
      const Vector3 dx = flight_.position(u) - flight_.position(w);
      if (std::abs(dx[axis]) > radius[u] + radius[w] + cap_reach_[u] + cap_reach_[w]) return;
      const T gap = dx.norm() - radius[u] - radius[w];
      if (gap > cap_reach_[u] + cap_reach_[w]) return;
      // Both free: their relative motion is exactly linear (gravity cancels), so the gap
      // they can close is the approach along the relative path within h.
      const Vector3 dv = flight_.velocity(u) - flight_.velocity(w);
      const T margin = own_reach_[u] - speed_[u] * h + own_reach_[w] - speed_[w] * h;
      close_pairs_.push_back(
          {gap, closest_approach(dx, dv, h) - radius[u] - radius[w] - margin, u, w});
    };
    // The distance prefilter, without a branch per pair: every pair of a batch that has one
    // within reach is written as x << 32 | y, and kept by advancing the count when it passes
    // (most batches have none); the exact tests follow, in the order found.
    const T *sx = sorted_[0].data(), *sy = sorted_[1].data(), *sz = sorted_[2].data(),
            *sr = sorted_[3].data();
    std::size_t found = 0;
    for (std::uint32_t x = 0; x < n; ++x) {
      const std::uint32_t k = cell_of_[cell_members_[x]];
      const std::uint32_t end = cell_start_[std::min(k + 1 + reach_slabs, slabs)];
      if (scan_found_.size() < found + (end - x))  // room for every pair x can write
        scan_found_.resize(std::max(2 * scan_found_.size(), found + (end - x) + 256));
      std::uint64_t* out = scan_found_.data();
      std::size_t count = found;  // a local: `out` could alias a size_t in memory
      const T xp = sx[x], yp = sy[x], zp = sz[x], rp = sr[x];
      // x against y .. y + lanes of S (a batch, or T).
      const auto within = [&]<class S>(std::uint32_t y) {
        return within_prefilter<S>(sx, sy, sz, sr, y, xp, yp, zp, rp);
      };
      const auto keep = [&](std::uint32_t y, bool near) {
        out[count] = std::uint64_t(x) << 32 | y;
        count += near;
      };
      detail::scan_in_batches<T>(x + 1, end, within, keep);
      found = count;
    }
    for (std::size_t k = 0; k < found; ++k)
      test(cell_members_[scan_found_[k] >> 32], cell_members_[std::uint32_t(scan_found_[k])]);
    for (bool changed = true; changed;) {
      changed = false;
      for (const ClosePair& p : close_pairs_) {
        if (active_[p.u] && active_[p.w]) continue;
        const bool touch = active_[p.u] || active_[p.w]
                               ? !(p.gap > (active_[p.u] ? cap_reach_[p.u] : own_reach_[p.u]) +
                                               (active_[p.w] ? cap_reach_[p.w] : own_reach_[p.w]))
                               : !(p.free_gap > T(0));
        if (touch) {
          active_[p.u] = active_[p.w] = 1;
          changed = true;
        }
      }
    }
  }

  static constexpr std::size_t certificate_active_limit = 32;

  /// The pair prefilter's reach over the exact rules' (roundings).
  static constexpr T prefilter_slack = T(1.0001);
  /// Whether shots q .. q + lanes of S (an xsimd batch, or T) of the arrays x, y, z, widest
  /// are within the prefilter's reach of a shot at (xp, yp, zp) whose widest reach is wp.
  template <class S>
  static auto within_prefilter(const T* x, const T* y, const T* z, const T* widest,
                               std::uint32_t q, T xp, T yp, T zp, T wp) noexcept {
    const auto load = [q](const T* a) { return load_lanes<S>(a, q); };
    const S reach = (S(wp) + load(widest)) * prefilter_slack;
    const S dx = S(xp) - load(x), dy = S(yp) - load(y), dz = S(zp) - load(z);
    return !(dx * dx + dy * dy + dz * dz > reach * reach);
  }

  /// The least time from now at which free shot u's linear path relative to another free
  /// shot comes within their reach by the second rule of activate_close_pairs, widened by a
  /// relative 1e-6 (far beyond the roundings of the positions the ballistic steps give and of
  /// the rule's own arithmetic); infinity if it never does.
  T free_touch_time(std::uint32_t u, std::size_t n) const {
    const T *x = flight_.x[0].data(), *y = flight_.x[1].data(), *z = flight_.x[2].data();
    const T *vx = flight_.v[0].data(), *vy = flight_.v[1].data(), *vz = flight_.v[2].data();
    const T *part = margin_part_.data(), *free = free_flag_.data();
    const T xp = x[u], yp = y[u], zp = z[u], wxp = vx[u], wyp = vy[u], wzp = vz[u];
    const T pp = part[u];
    constexpr T widening = T(1) + T(1e-6);
    const auto time_of = [&]<class S>(std::size_t w) {
      const auto load = [w](const T* a) { return load_lanes<S>(a, w); };
      const S t = first_within<T, S>(S(xp) - load(x), S(yp) - load(y), S(zp) - load(z),
                                     S(wxp) - load(vx), S(wyp) - load(vy), S(wzp) - load(vz),
                                     (S(pp) + load(part)) * widening);
      return select(load(free) > S(T(0)), t, S(std::numeric_limits<T>::infinity()));
    };
    using B = xsimd::batch<T>;
    T least = std::numeric_limits<T>::infinity();
    // [0, u) and (u, n): a shot is within reach of itself.
    for (const auto& [begin, end] : {std::pair{std::size_t(0), std::size_t(u)},
                                    std::pair{std::size_t(u) + 1, n}}) {
      std::size_t w = begin;
      if (end - begin >= B::size) {
        B batch_least(std::numeric_limits<T>::infinity());
        for (; w + B::size <= end; w += B::size)
          batch_least = xsimd::min(batch_least, time_of.template operator()<B>(w));
        alignas(64) T lanes[B::size];
        batch_least.store_aligned(lanes);
        for (const T t : lanes) least = std::min(least, t);
      }
      for (; w < end; ++w) least = std::min(least, time_of.template operator()<T>(w));
    }
    return least;
  }

  /// The bound of active shots assumed no shot outruns v_cap within the macro step.
  void check_speed_cap(T v_cap) const {
    for (std::size_t i = 0; i < store_.size(); ++i) {
      const T speed = store_.velocity[i].norm();
      if (!(speed <= v_cap))
        throw simulation_error(
            "multi-rate stepping: shot " + std::to_string(store_.id(i)) + " at step " +
            std::to_string(steps_) + " (t = " + detail::format_value(time_) +
            " s) has speed " + detail::format_value(speed) + " m/s above the macro step's cap " +
            detail::format_value(v_cap) +
            " m/s (multi_rate.speed_margin times the fastest shot); raise speed_margin");
    }
  }

  /// The gap between a sphere and the wall (minus the overlap), by the wall's cheap test if it
  /// has one.
  template <class Wall>
  static T wall_gap(const Wall& wall, const Vector3& centre, T radius) {
    if constexpr (requires { wall.gap(centre, radius); }) return wall.gap(centre, radius);
    else return -wall.contact(centre, radius).overlap;
  }

  /// The distance from the point (x, y, z) to the segment from a to b, of T or of an xsimd
  /// batch of points.
  template <class S>
  static S segment_distance(const S& x, const S& y, const S& z, const Vector3& a,
                            const Vector3& b) noexcept {
    using std::max, std::min, std::sqrt;
    const Vector3 ab = b - a;
    const T length2 = ab.squaredNorm();
    const S ax = x - a.x(), ay = y - a.y(), az = z - a.z();
    S t(0);  // the fraction of the way from a to b of the nearest point
    if (length2 > T(0))
      t = min(max((ax * ab.x() + ay * ab.y() + az * ab.z()) / length2, S(0)), S(1));
    const S dx = ax - t * ab.x(), dy = ay - t * ab.y(), dz = az - t * ab.z();
    return sqrt(dx * dx + dy * dy + dz * dz);
  }

  /// A shot with a NaN or infinite position fails every domain test: stop with a diagnostic
  /// instead of removing it as if it had left.
  void require_finite_state(const ParticleStore<T>& s, std::size_t i) const {
    const Vector3 x = s.position[i], v = s.velocity[i];
    if (std::isfinite(x.sum()) && std::isfinite(v.sum())) return;
    throw simulation_error("shot " + std::to_string(s.id(i)) + " at step " +
                           std::to_string(steps_) + " (t = " + detail::format_value(time_) +
                           " s) has a non-finite state: position " + detail::format_vector(x) +
                           ", velocity " + detail::format_vector(v));
  }

  /// The domain's six bounds; contains() is the domain test (NaN is outside) of a shot (S = T,
  /// a bool) or of an xsimd batch of shots (a batch_bool), with `&` rather than `&&`.
  struct DomainBounds {
    T lo[3], hi[3];
    template <class S>
    auto contains(const S& x, const S& y, const S& z) const noexcept {
      return (x >= S(lo[0])) & (x <= S(hi[0])) & (y >= S(lo[1])) & (y <= S(hi[1])) &
             (z >= S(lo[2])) & (z <= S(hi[2]));
    }
  };
  DomainBounds domain_bounds() const noexcept {
    const auto& lo = settings_.domain_lower;
    const auto& hi = settings_.domain_upper;
    return {{lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}};
  }

  /// sort_active's copy of every shot in flight: the particle store's shots, then the
  /// ballistic store's (the unified index u), as plain arrays.
  struct FlightArrays {
    std::array<std::vector<T>, 3> x, v;  ///< position and velocity components
    std::vector<T> radius;

    void fill(const ParticleStore<T>& a, const ParticleStore<T>& b) {
      const std::size_t n = a.size() + b.size();
      for (int c = 0; c < 3; ++c) {
        x[c].resize(n);
        v[c].resize(n);
        std::copy_n(a.position.component(c), a.size(), x[c].begin());
        std::copy_n(b.position.component(c), b.size(), x[c].begin() + a.size());
        std::copy_n(a.velocity.component(c), a.size(), v[c].begin());
        std::copy_n(b.velocity.component(c), b.size(), v[c].begin() + a.size());
      }
      radius.resize(n);
      std::copy_n(a.radius(), a.size(), radius.begin());
      std::copy_n(b.radius(), b.size(), radius.begin() + a.size());
    }
    [[nodiscard]] Vector3 position(std::size_t u) const { return {x[0][u], x[1][u], x[2][u]}; }
    [[nodiscard]] Vector3 velocity(std::size_t u) const { return {v[0][u], v[1][u], v[2][u]}; }
  };
  struct ClosePair {
    T gap;       ///< now
    T free_gap;  ///< smallest within the macro step if both fly free (margins taken off)
    std::uint32_t u, w;
  };

  /// Smallest |dx + t dv| over t in [0, h].
  static T closest_approach(const Vector3& dx, const Vector3& dv, T h) noexcept {
    const T dv2 = dv.squaredNorm();
    const T t = dv2 > T(0) ? std::clamp(-dx.dot(dv) / dv2, T(0), h) : T(0);
    return (dx + t * dv).norm();
  }

  // ---- resolved shot-target contacts -------------------------------------------------------

  /// A shot on a resolved contact's trajectory: its state at the coming step boundaries.
  struct ResolvedContactState {
    TargetImpact<T> impact;          ///< complete record, sent when the shot is released
    std::vector<Body<T>> samples;    ///< state at the boundaries while the contact lasts
    std::size_t next = 0;
    Body<T> after;                   ///< state at after_time, the contact over
    T after_time = T(0);
    T work = T(0);                   ///< kinetic energy booked so far (J)
    template <class Archive>
    void checkpoint(Archive& a) {
      a(impact);
      a(samples);
      a(next);
      a(after);
      a(after_time);
      a(work);
    }
  };

  static Body<T> body_from(const ParticleStore<T>& s, std::size_t i) {
    Body<T> b;
    b.position = s.position[i];
    b.velocity = s.velocity[i];
    b.angular_velocity = s.angular_velocity[i];
    b.radius = s.radius(i);
    b.mass = s.mass(i);
    b.inverse_inertia = s.inverse_inertia(i);
    return b;
  }

  /// Puts a shot on its trajectory `steps` fine steps on (one, or a ballistic jump's; once the
  /// contact is over, ballistically after it), books the kinetic-energy change as shot-target
  /// work, and releases finished contacts.
  void follow_resolved_contacts(std::size_t steps = 1) {
    if (resolved_.empty()) return;
    released_.clear();
    for (auto& [id, c] : resolved_) {
      const std::size_t i = store_.index_of(id);
      if (i >= store_.size()) continue;
      Body<T> b;
      if (c.samples.size() - c.next >= steps) {
        c.next += steps;
        b = c.samples[c.next - 1];
      } else {
        const T t = time_ - c.after_time;
        b = c.after;
        b.position += t * c.after.velocity + (T(0.5) * t * t) * settings_.gravity;
        b.velocity += t * settings_.gravity;
        released_.push_back(id);
      }
      if (quiet_stamp_ == store_.changes()) set_wake(i, 0);  // moved by its trajectory
      const T before = store_.kinetic_energy(i);
      note_jump(Vector3(b.position - store_.position[i]));
      store_.position.set(i, b.position);
      store_.velocity.set(i, b.velocity);
      store_.angular_velocity.set(i, b.angular_velocity);
      note_speed(i);
      const T w = store_.kinetic_energy(i) - before;
      c.work += w;
      energy_.shot_target_work += w;
    }
    std::sort(released_.begin(), released_.end());
    for (const id_type id : released_) {
      const auto it = resolved_.find(id);
      TargetImpact<T> r = it->second.impact;
      r.energy_loss = -it->second.work;  // what the ledger booked (includes gravity's share)
      resolved_.erase(it);
      ++target_impacts_;
      ++resolved_impacts_;
      std::apply([&](auto&... o) { (notify_target(o, r), ...); }, observers_);
    }
  }

  /// A mesh reports no gap to predict the touch from: its contacts are all sampled by dt.
  void resolve_new_target_contacts(const MeshTarget<T>&) {}

  /// After the last kick: shots that will touch a face of the target within the next step and
  /// have no other shot in reach get their contact integrated now, from the exact touch.
  template <class Wall>
  void resolve_new_target_contacts(const Wall& wall) {
    const T dt = settings_.time_step;
    candidates_.clear();
    for (const std::uint32_t i : near_wall()) {  // the others are far (target_contacts)
      const Vector3 v = store_.velocity[i];
      const WallContact<T>& c = wall_contacts_[i];  // from this step's force evaluation
      const T gap = -c.overlap, approach = -v.dot(c.normal);
      if (!(gap >= T(0)) || !(approach > T(0)) || gap > approach * dt) continue;
      if (target_.count(TargetKey{store_.id(i), 0}) || resolved_.count(store_.id(i))) continue;
      candidates_.push_back(std::uint32_t(i));
    }
    if (candidates_.empty()) return;
    if constexpr (has_shot_shot) mark_crowded_candidates(dt);
    for (const std::uint32_t i : candidates_) {
      if constexpr (has_shot_shot)
        if (crowded_[i]) continue;
      start_resolved_contact(wall, i, dt);
    }
  }

  /// Time within which a candidate's contact is over, with margin: the elastic duration at
  /// its approach speed, doubled for damping (t_c / t_el <= 1.3 down to e = 0.2), plus a step.
  T contact_horizon(std::size_t i, T approach, T dt) const {
    return T(2) * hertz_contact_duration(target_pair(i), approach) + T(2) * dt;
  }

  /// crowded_[i]: another shot could come into contact with candidate i before its contact
  /// is over (their relative speed times the horizon closes the gap). Checked against every
  /// shot, not only the pair list, so a skin smaller than the reach does not hide one.
  /// In xsimd batches over the other shots (the same formula for the tail's scalars).
  void mark_crowded_candidates(T dt) {
    crowded_.assign(store_.size(), 0);
    const std::size_t n = store_.size();
    const T *x = store_.position.x(), *y = store_.position.y(), *z = store_.position.z();
    const T *vx = store_.velocity.x(), *vy = store_.velocity.y(), *vz = store_.velocity.z();
    const T* r = store_.radius();
    for (const std::uint32_t i : candidates_) {
      const Vector3 vi = store_.velocity[i];
      const T approach = std::max(T(1e-12), T(-vi.dot(wall_contacts_[i].normal)));
      const T horizon = contact_horizon(i, approach, dt);
      const auto crowds = [&]<class S>(std::size_t j) {
        using std::sqrt;
        const auto load = [j](const T* p) { return load_lanes<S>(p, j); };
        const S dx = x[i] - load(x), dy = y[i] - load(y), dz = z[i] - load(z);
        const S gap = sqrt(dx * dx + dy * dy + dz * dz) - r[i] - load(r);
        const S dvx = vx[i] - load(vx), dvy = vy[i] - load(vy), dvz = vz[i] - load(vz);
        return gap <= sqrt(dvx * dvx + dvy * dvy + dvz * dvz) * horizon;
      };
      unsigned char crowded = 0;
      detail::scan_in_batches<T>(std::size_t(0), n, crowds, [&](std::size_t j, bool near) {
        crowded |= (near & (j != i));
      });
      crowded_[i] = crowded;
    }
  }

  template <class Wall>
  void start_resolved_contact(const Wall& wall, std::uint32_t i, T dt) {
    const T radius = store_.radius(i);
    Body<T> shot = body_from(store_, i);
    const WallContact<T> now = wall.contact(shot.position, radius);
    const T tau = -now.overlap / -shot.velocity.dot(now.normal);  // to the touch, ballistic
    shot.position += tau * shot.velocity + (T(0.5) * tau * tau) * settings_.gravity;
    shot.velocity += tau * settings_.gravity;
    const WallContact<T> touch = wall.contact(shot.position, radius);
    // Faces only: at an edge or a corner the normal turns during the contact.
    if (!(touch.normal.dot(now.normal) > T(1) - T(1e-9)) ||
        !(std::abs(touch.overlap) <= T(1e-9) * radius))
      return;
    ResolvedContactState c;
    c.impact = describe_impact(i, shot.velocity, touch, time_ + tau);
    ImpactSetup<T> setup;
    setup.shot = shot;
    setup.pair = target_pair(i);
    setup.normal_restitution = double(c.impact.normal_restitution);
    setup.tangential_restitution = double(c.impact.tangential_restitution);
    setup.friction = double(settings_.shot_target_friction);
    setup.wall_normal = touch.normal;
    setup.wall_point = touch.point;
    setup.gravity = settings_.gravity;
    const double elastic = double(hertz_contact_duration(setup.pair, c.impact.normal_speed));
    // Room for the samples of a contact up to twice the elastic duration (a damped one lasts
    // longer), so that they are not moved as they arrive.
    c.samples.reserve(std::size_t(2 * elastic / double(dt)) + 4);
    const auto result = simulate_impact(
        law_, setup,
        ResolvedContact::for_step(double(dt), elastic, settings_.resolved_steps_per_contact),
        double(dt - tau), double(dt),
        [&](const Body<T>& b, const std::optional<Body<T>>&) { c.samples.push_back(b); });
    c.after = result.shot_after;
    c.after_time = time_ + tau + T(result.elapsed);
    // The peak force and duration of the model's continuous-time contact where the law has
    // smooth variables; its steps meet them only to their step (~1 % at 64 steps).
    const auto exact = continuous_wall_impact(law_, setup.pair, setup.normal_restitution,
                                              c.impact.normal_speed);
    c.impact.peak_normal_force = T(exact ? exact->peak_normal_force : result.peak_normal_force);
    c.impact.duration = T(exact ? exact->contact_duration : result.contact_duration);
    c.impact.energy_loss = T(result.kinetic_energy_in - result.kinetic_energy_out);
    c.impact.rebound_velocity = result.rebound_velocity;
    resolved_.emplace(store_.id(i), std::move(c));
  }

  /// A resolved contact whose shot now touches another shot goes back to dt-sampling: its
  /// episode continues as an ordinary one (the CoR then comes from the continuous-time map).
  void abort_crowded_resolved_contacts() {
    const auto view = pairs_.pairs();
    aborted_.clear();
    for (const std::uint32_t k : touching_) {
      const std::uint32_t i = view.first(k), j = view.second(k);
      for (const std::uint32_t m : {i, j})
        if (resolved_.count(store_.id(m))) aborted_.push_back(store_.id(m));
    }
    std::sort(aborted_.begin(), aborted_.end());
    aborted_.erase(std::unique(aborted_.begin(), aborted_.end()), aborted_.end());
    for (const id_type id : aborted_) {
      const auto it = resolved_.find(id);
      const std::size_t i = store_.index_of(id);
      TargetEpisode& e = target_[TargetKey{id, 0}];
      e.extra.impact = it->second.impact;
      // What it can still give: the shot's kinetic energy now and the energy stored in the
      // contact, at most the translational energy it came in with.
      e.extra.kinetic_energy = T(0.5) * store_.mass(i) * e.extra.impact.velocity.squaredNorm() +
                               store_.kinetic_energy(i);
      e.work = it->second.work;
      e.peak_normal_force = T(0);
      e.steps_in_contact = std::uint32_t(it->second.next);
      e.coefficients = law_.coefficients(target_pair(i), double(e.extra.impact.normal_restitution),
                                         double(e.extra.impact.tangential_restitution),
                                         double(settings_.shot_target_friction), 0);
      resolved_.erase(it);
      ++aborted_resolved_;
    }
  }

  void start_pair_episode(PairEpisode& e, std::uint32_t i, std::uint32_t j, T approach) {
    e.extra.time = time_;
    e.extra.normal_speed = approach;
    e.extra.kinetic_energy = store_.kinetic_energy(i) + store_.kinetic_energy(j);
    const auto& m = settings_.shot_material;
    const PairProperties<T> p =
        sphere_sphere(m, store_.radius(i), store_.mass(i), m, store_.radius(j), store_.mass(j));
    const double e_ss = double(settings_.shot_shot_restitution);
    e.coefficients = law_.coefficients(p, e_ss, e_ss, double(settings_.shot_shot_friction), 0);
  }

  /// Ends the episodes the last evaluation did not touch, in id order (deterministic).
  void end_episodes() {
    const T dt = settings_.time_step;
    ended_target_.clear();
    for (const auto& [key, e] : target_)
      if (e.last_step != steps_) ended_target_.push_back(key);
    std::sort(ended_target_.begin(), ended_target_.end());
    for (const TargetKey& key : ended_target_) {
      const auto it = target_.find(key);
      const id_type id = key.lo;
      TargetImpact<T> r = it->second.extra.impact;
      r.peak_normal_force = it->second.peak_normal_force;
      r.duration = T(it->second.steps_in_contact) * dt;
      r.energy_loss = -it->second.work;
      const std::size_t i = store_.index_of(id);
      r.rebound_velocity = i < store_.size()
                               ? Vector3(store_.velocity[i])
                               : Vector3::Constant(std::numeric_limits<T>::quiet_NaN());
      target_.erase(it);
      ++target_impacts_;
      std::apply([&](auto&... o) { (notify_target(o, r), ...); }, observers_);
    }
    if constexpr (has_shot_shot) {
      ended_pairs_.clear();
      for (const auto& [key, e] : shot_)
        if (e.last_step != steps_) ended_pairs_.push_back(key);
      std::sort(ended_pairs_.begin(), ended_pairs_.end());
      for (const auto& key : ended_pairs_) {
        const auto it = shot_.find(key);
        ShotCollision<T> c;
        c.id_a = key.lo;
        c.id_b = key.hi;
        c.time = it->second.extra.time;
        c.normal_speed = it->second.extra.normal_speed;
        c.peak_normal_force = it->second.peak_normal_force;
        c.duration = T(it->second.steps_in_contact) * dt;
        c.energy_loss = -it->second.work;
        shot_.erase(it);
        std::apply([&](auto&... o) { (notify_pair(o, c), ...); }, observers_);
      }
    }
  }

  template <class O>
  static void notify_target(O& o, const TargetImpact<T>& r) {
    if constexpr (requires { o.on_target_impact(r); }) o.on_target_impact(r);
  }
  template <class O>
  static void notify_pair(O& o, const ShotCollision<T>& c) {
    if constexpr (requires { o.on_shot_collision(c); }) o.on_shot_collision(c);
  }

  SceneSettings<T> settings_;
  [[no_unique_address]] Law law_;
  [[no_unique_address]] Restitution restitution_;
  [[no_unique_address]] Pairs pairs_;
  EmitterT emitter_;
  [[no_unique_address]] observer_storage observers_;
  [[no_unique_address]] spot_storage spots_{};
  ParticleStore<T> store_;
  ParticleStore<T> ballistic_;  ///< multi-rate stepping: the free shots (else empty)
  std::vector<T> speed_, own_reach_, cap_reach_;
  std::vector<unsigned char> active_;
  FlightArrays flight_;  ///< sort_active's copy of the shots in flight
  std::vector<std::uint32_t> link_root_, linked_shots_;  ///< contact_speed_bound's sets
  std::vector<T> link_energy_, link_mass_;
  std::vector<T> wall_gap_;  ///< sort_active's gaps of those shots to a Box target
  // activate_close_pairs: the free shots' certificates (as ballistic_, absent without pairs),
  // those of the shots turning free (by particle-store index), and its work arrays.
  [[no_unique_address]] std::conditional_t<has_shot_shot, std::vector<T>, detail::Empty<7>>
      free_wake_{};
  std::vector<T> freed_wake_, widest_, free_flag_, margin_part_;
  std::vector<std::uint32_t> candidates_of_, newly_active_, to_scan_;
  // activate_close_pairs_by_sweep's slabs, pairs found and shots in slab order (x, y, z, reach).
  std::vector<std::uint32_t> cell_start_, cell_of_, cell_members_;
  std::vector<ClosePair> close_pairs_;
  std::vector<std::uint64_t> scan_found_;
  std::array<std::vector<T>, 4> sorted_;
  // The shots a contact pushed in the last force evaluation (each once), valid while the
  // particle store's changes() equals forced_stamp_ (sparse_forces).
  static constexpr std::uint64_t no_forced_list = std::numeric_limits<std::uint64_t>::max();
  std::vector<std::uint32_t> forced_;
  std::vector<unsigned char> forced_flag_;
  std::uint64_t forced_stamp_ = no_forced_list;
  // Quiet shots (list_near_wall): the step at which each must be tested again, valid while
  // the particle store's changes() equals quiet_stamp_; this step's due shots (found at step
  // due_step_) and shots_to_check()'s list (checked_step_).
  std::vector<double> wake_, wake_block_min_;
  std::vector<std::uint32_t> due_, checked_, pushed_;
  std::size_t due_count_ = 0;
  std::uint64_t quiet_stamp_ = no_forced_list;
  std::uint64_t due_step_ = no_forced_list, checked_step_ = no_forced_list;
  // update_pairs' travel bound: while speed_known, speed_squared bounds every shot's
  // travel_speed_squared in the particle store, speed is its square root (taken when it
  // changes, not at every step); jump is this step's largest non-drift move; drift_rounding is
  // 16 eps of the domain's largest coordinate (set at construction).
  struct TravelBound {
    bool speed_known = false;
    T speed_squared = T(0);
    T speed = T(0);
    void set_speed_squared(T value) noexcept {
      speed_squared = value;
      speed = std::sqrt(value);
    }
    T jump = T(0);
    T drift_rounding = T(0);
  };
  [[no_unique_address]] std::conditional_t<pairs_take_travel, TravelBound, detail::Empty<5>>
      travel_{};
  std::vector<ParticleInit<T>> moving_;
  std::vector<id_type> moving_ids_;
  id_type next_shot_id_ = 0;
  std::vector<PendingShot> pending_;
  std::size_t deferred_emissions_ = 0;
  std::uint64_t fine_particle_steps_ = 0;
  target_contact_storage target_;
  detail::FlatMap<id_type, ResolvedContactState, detail::IdHash> resolved_;
  std::vector<id_type> released_, aborted_;
  std::vector<std::uint32_t> candidates_;
  std::vector<unsigned char> crowded_;
  std::vector<WallContact<T>> wall_contacts_;  ///< of the shots in near_wall_ only
  std::vector<std::uint32_t> near_wall_;       ///< shots near the target (near_wall())
  std::size_t near_count_ = 0;                 ///< how many of near_wall_ are this step's
  std::vector<T> near_flag_;                   ///< list_near_wall's flags (1 or 0)
  std::optional<Box<T>> mesh_box_;             ///< a mesh target's enclosing_box
  std::size_t resolved_impacts_ = 0, aborted_resolved_ = 0;
  [[no_unique_address]] pair_contact_storage shot_{};
  std::vector<TargetKey> ended_target_;
  std::vector<WallContact<T>> mesh_contacts_;
  /// The force pass's order of the shot-shot episodes (evaluate_forces); absent without pairs.
  [[no_unique_address]] std::conditional_t<has_shot_shot, std::vector<std::uint32_t>,
                                           detail::Empty<3>> pair_order_{};
  /// Each of those pairs' overlap over the smaller radius (evaluate_pair_laws).
  [[no_unique_address]] std::conditional_t<has_shot_shot, std::vector<T>, detail::Empty<8>>
      pair_overlap_fraction_{};
  /// Each shot-shot episode's share of a kick's energy (kick), summed in episode order.
  [[no_unique_address]] std::conditional_t<has_shot_shot, std::vector<T>, detail::Empty<9>>
      episode_work_{};
  /// This evaluation's pairs in contact (list_touching_pairs); absent without pairs.
  [[no_unique_address]] std::conditional_t<has_shot_shot, std::vector<std::uint32_t>,
                                           detail::Empty<6>> touching_{};
  [[no_unique_address]] std::conditional_t<has_shot_shot, std::vector<detail::PairIdKey>,
                                           detail::Empty<2>> ended_pairs_{};
  /// With threads, each chunk's part of touching_ (list_touching_pairs).
  [[no_unique_address]] std::conditional_t<has_shot_shot,
                                           std::vector<std::vector<std::uint32_t>>,
                                           detail::Empty<10>> touching_parts_{};
  /// Each touching pair's episode index, or ~0 if it has none yet (find_pair_episodes).
  [[no_unique_address]] std::conditional_t<has_shot_shot, std::vector<std::uint32_t>,
                                           detail::Empty<11>> pair_found_{};
  EnergyLedger<T> energy_;
  DeepestContact deepest_{};
  T start_time_ = T(0);
  T time_ = T(0);
  std::uint64_t steps_ = 0;
  std::uint64_t particle_steps_ = 0;
  std::size_t shots_emitted_ = 0;
  std::size_t shots_removed_ = 0;
  std::size_t target_impacts_ = 0;
  bool has_gravity_ = false;
};

}  // namespace peendem
