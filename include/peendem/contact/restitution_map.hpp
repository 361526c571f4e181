// peendem/contact/restitution_map.hpp: the map from dimensionless damping alpha to the
// coefficient of restitution a normal law delivers, and its inverse.
//
// With F_n = F_e(delta) + alpha * damping_scale(delta) * v, scaling delta by d0 and time by t0
// (normal.hpp) turns every impact into the same equation, D'' = -(f(D) + alpha g(D) D'),
// D(0) = 0, D'(0) = 1, whose rebound speed |D'| at the end of contact is the CoR. It depends on
// alpha, on whether the force may pull (tension) and, for a discrete scheme, on the step in
// units of t0 and on where the first step falls relative to the touch. peendem's resolved
// contacts start exactly at the touch and take a fixed number of steps per elastic contact
// duration, so their discrete trajectory is the same for every impact: its CoR is computed
// here, with the very scheme they use (velocity Verlet, damping on the half-step velocity),
// once per (law, tension rule, steps) and inverted, which makes the delivered CoR exact at any
// step count. steps = 0 asks for the continuous-time map: adaptive fifth-order steps in
// variables that make the impact smooth (continuous_rebound), for laws that name them, else
// Richardson-extrapolated fine steps of the scheme.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <tuple>
#include <vector>

#include "peendem/core/error.hpp"

// The maps round alike in every translation unit: GCC would otherwise fuse multiplies and adds
// (-ffp-contract=fast) wherever inlining happens to bring them together, which differs from
// one program to another, so two programs of one build would hold maps a few ulp apart and
// their chaotic scenes would part. (Clang fuses within an expression only, the same anywhere.)
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC push_options
#pragma GCC optimize("fp-contract=off")
#endif

namespace peendem {

/// The universal dimensionless impact, advanced with the scheme of resolved contacts.
/// Returns the rebound speed in units of the impact speed.
template <class Normal>
double dimensionless_rebound(double alpha, bool no_tension, int steps_per_contact,
                             double* duration_out = nullptr, double* max_overlap_out = nullptr) {
  // Unit system: k = 1, m* = 1, v = 1, so t0 = d0 = 1.
  const double h = Normal::elastic_duration_in_time_scales / steps_per_contact;
  auto force = [&](double d, double v) {
    if (d <= 0) return 0.0;
    double f = Normal::elastic_force(1.0, d) + alpha * Normal::damping_scale(1.0, d) * v;
    return (no_tension && f < 0) ? 0.0 : f;
  };
  double d = 0, v = 1, a = 0, max_d = 0;  // v: approach speed; contact starts at d = 0
  long step = 0;
  const long max_steps = 1000L * steps_per_contact;
  for (; step < max_steps; ++step) {
    const double v_half = v + 0.5 * h * a;
    d += h * v_half;
    const double f = force(d, v_half);
    a = -f;
    v = v_half + 0.5 * h * a;
    max_d = std::max(max_d, d);
    if (v < 0 && (d <= 0 || (no_tension && f <= 0))) break;
  }
  if (duration_out) *duration_out = (step + 1) * h;
  if (max_overlap_out) *max_overlap_out = max_d;
  return -v;
}

namespace detail {

/// The dimensionless impact in variables that make it smooth, for normal laws with an
/// `impact_smoothing_power` m: the overlap D = u^m and a Sundman time tau, dt = u^(m-1) dtau:
///     du/dtau = v / m,  dv/dtau = -u^(m-1) (f(D) + alpha g(D) v),  dt/dtau = u^(m-1),
/// from u = 0, v = 1, t = 0. For Hertz (m = 4) the right-hand sides are the polynomials v / 4,
/// -(u^9 + alpha u^4 v) and u^3: smooth through the touch, where D'' = -(D^1.5 + alpha D^0.25 D')
/// is not (which limits any time-stepping scheme to first order there).
template <class Normal>
struct SmoothImpact {
  static constexpr int m = Normal::impact_smoothing_power;
  static_assert(m >= 1, "impact_smoothing_power: a positive integer");
  struct State {
    double u, v, t;
  };
  double alpha;
  bool no_tension;

  static double power(double u, int k) {
    double r = 1;
    for (int i = 0; i < k; ++i) r *= u;
    return r;
  }
  /// The normal force (before a no-tension clamp) at u and closing speed v.
  double force(double u, double v) const {
    const double overlap = power(u, m);
    return Normal::elastic_force(1.0, overlap) + alpha * Normal::damping_scale(1.0, overlap) * v;
  }
  State rate(const State& s) const {
    const double dt_dtau = power(s.u, m - 1);
    return {s.v / m, -dt_dtau * force(s.u, s.v), dt_dtau};
  }
  static State along(const State& s, double h, const State& k) {
    return {s.u + h * k.u, s.v + h * k.v, s.t + h * k.t};
  }
  /// Classic RK4 by h from s, whose rate is k1.
  State rk4(const State& s, const State& k1, double h) const {
    const State k2 = rate(along(s, h / 2, k1));
    const State k3 = rate(along(s, h / 2, k2));
    const State k4 = rate(along(s, h, k3));
    const auto mix = [&](double a, double b1, double b2, double b3, double b4) {
      return a + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4);
    };
    return {mix(s.u, k1.u, k2.u, k3.u, k4.u), mix(s.v, k1.v, k2.v, k3.v, k4.v),
            mix(s.t, k1.t, k2.t, k3.t, k4.t)};
  }
  /// Two half steps extrapolated with the whole step (fifth order); `error`: the estimate of
  /// the half steps' error in u and v.
  State step(const State& s, double h, double& error) const {
    const State k1 = rate(s);
    const State whole = rk4(s, k1, h);
    const State mid = rk4(s, k1, h / 2);
    const State halves = rk4(mid, rate(mid), h / 2);
    error = std::max(std::abs(halves.u - whole.u), std::abs(halves.v - whole.v)) / 15;
    const auto extrapolate = [](double a, double b) { return a + (a - b) / 15; };
    return {extrapolate(halves.u, whole.u), extrapolate(halves.v, whole.v),
            extrapolate(halves.t, whole.t)};
  }
  /// Positive while the contact lasts, crossing zero where it ends: u (the overlap vanishes)
  /// or, when the force may not pull and there is damping, also f / g + alpha v (the force
  /// vanishes; g > 0).
  double contact_left(const State& s) const {
    if (!no_tension || !(alpha > 0)) return s.u;
    const double overlap = power(s.u, m), scale = Normal::damping_scale(1.0, overlap);
    const double elastic_per_scale = scale > 0 ? Normal::elastic_force(1.0, overlap) / scale : 0.0;
    return std::min(s.u, elastic_per_scale + alpha * s.v);
  }
};

}  // namespace detail

/// The continuous-time figures of the universal dimensionless impact, in its scales (impact
/// speed v, time t0, force F_e(d0); normal.hpp).
struct ContinuousImpact {
  double rebound = 0;     ///< rebound speed over impact speed: the CoR
  double duration = 0;    ///< contact duration over t0
  double peak_force = 0;  ///< largest normal force (after a no-tension clamp) over F_e(d0)
};

/// The universal dimensionless impact in continuous time, to ~1e-10: adaptive fifth-order
/// steps in the smooth variables of detail::SmoothImpact, the end of contact located by the
/// Illinois method on the last step's size, the peak force by golden-section search over the
/// two steps around the largest step-end force. Needs the normal law's
/// `impact_smoothing_power`. If the contact has not ended after 100 elastic durations (damping
/// that holds the bodies together), the rebound is minus the speed then (about zero).
template <class Normal>
ContinuousImpact continuous_impact(double alpha, bool no_tension) {
  using Impact = detail::SmoothImpact<Normal>;
  using State = typename Impact::State;
  const Impact impact{alpha, no_tension};
  constexpr double tolerance = 1e-10;  // per step, in u and v (both of order 1)
  const double longest = 100 * Normal::elastic_duration_in_time_scales;
  const auto ended = [&](const State& s) { return s.v < 0 && impact.contact_left(s) <= 0; };
  const auto force = [&](const State& s) {
    const double f = impact.force(s.u, s.v);
    return no_tension ? std::max(f, 0.0) : f;
  };
  // The largest step-end force so far: the step it ends, from peak_from, spans peak_span
  // together with the step after it (added when that one is taken).
  double peak = 0, peak_span = 0;
  State peak_from{0, 1, 0};
  bool peak_needs_next = false;
  const auto refine_peak = [&] {
    constexpr double golden = 0.6180339887498949;
    const auto at = [&](double c) {
      double ignored;
      return force(impact.step(peak_from, c, ignored));
    };
    // Golden-section search, one new force per narrowing: after 30 the bracket is 5e-7 of the
    // span, and the force, flat at its peak, is then within ~1e-13 of it.
    double a = 0, b = peak_span, c = b - golden * (b - a), d = a + golden * (b - a);
    double fc = at(c), fd = at(d);
    for (int k = 0; k < 30; ++k) {
      if (fc < fd) {
        a = c, c = d, fc = fd;
        d = a + golden * (b - a), fd = at(d);
      } else {
        b = d, d = c, fd = fc;
        c = b - golden * (b - a), fc = at(c);
      }
    }
    return std::max({peak, fc, fd});
  };
  ContinuousImpact out;
  State s{0, 1, 0};
  double h = 1e-2;  // in tau
  for (int attempt = 0; attempt < 1000000 && s.t < longest; ++attempt) {
    double error;
    const State next = impact.step(s, h, error);
    const double grow = 0.9 * std::pow(tolerance / std::max(error, 1e-300), 0.2);
    if (!(error <= tolerance)) {  // also NaN: retry shorter
      h *= std::isfinite(grow) ? std::max(0.2, grow) : 0.2;
      continue;
    }
    if (peak_needs_next) peak_span += h, peak_needs_next = false;
    if (!ended(next)) {
      if (force(next) > peak) peak = force(next), peak_from = s, peak_span = h, peak_needs_next = true;
      s = next;
      h *= std::min(4.0, grow);
      continue;
    }
    // The end lies in (0, h] after s: Illinois on the step size, contact_left > 0 at a.
    double a = 0, left_a = impact.contact_left(s), b = h, left_b = impact.contact_left(next);
    State end = next;
    int kept = 0;  // side kept twice in a row: halve the other end's value
    for (int k = 0; k < 200 && b - a > 1e-15 * h && left_b < 0; ++k) {
      const double c = left_a > 0 ? b - left_b * (b - a) / (left_b - left_a) : 0.5 * (a + b);
      double ignored;
      const State at = impact.step(s, c, ignored);
      const double left = impact.contact_left(at);
      if (left <= 0 && at.v < 0) {
        b = c, left_b = left, end = at;
        if (kept == -1) left_a /= 2;
        kept = -1;
      } else {
        a = c, left_a = left;
        if (kept == 1) left_b /= 2;
        kept = 1;
      }
    }
    out.rebound = -end.v;
    out.duration = end.t;
    out.peak_force = refine_peak();
    return out;
  }
  out.rebound = -s.v;
  out.duration = s.t;
  out.peak_force = peak;
  return out;
}

/// The continuous-time rebound speed (CoR) of continuous_impact; `duration_out` (in t0) if given.
template <class Normal>
double continuous_rebound(double alpha, bool no_tension, double* duration_out = nullptr) {
  const ContinuousImpact r = continuous_impact<Normal>(alpha, no_tension);
  if (duration_out) *duration_out = r.duration;
  return r.rebound;
}

/// e(alpha) tabulated and inverted by monotone cubic (Fritsch-Carlson) interpolation in ln e.
/// The continuous-time map of a law with smooth variables also tabulates the impact's peak force
/// and duration against alpha (peak_force_at, duration_at).
///
/// The table is computed where it is read. Its coarse nodes (alpha = expm1(u), u uniform) come
/// in order, as far as a query needs them; the nodes that refine the interval between two
/// coarse ones (bisection wherever ln e changes by more than a set step: e(alpha) steepens
/// without bound where the damping approaches the value at which the rebound vanishes) come
/// when a query falls in that interval or next to it. A scene with one or two CoRs computes a
/// few dozen impacts instead of the whole table's hundreds (Hertz with tension: 186 in
/// continuous time, 992 for a resolved contact's map at 64 steps). Every node is a function of its
/// interval's ends alone, so what a query returns does not depend on the queries before it.
/// Queries are thread-safe; one whose interval is ready takes no lock.
class RestitutionMap {
public:
  static constexpr double smallest_restitution = 2e-3;

  /// The map of the normal law, the tension rule and the steps per contact (0: continuous
  /// time). Nothing is computed before the first query.
  template <class Normal>
  static std::unique_ptr<RestitutionMap> create(bool no_tension, int steps_per_contact) {
    return std::unique_ptr<RestitutionMap>(
        new RestitutionMap(&impact_of<Normal>, no_tension, steps_per_contact));
  }
  RestitutionMap(const RestitutionMap&) = delete;
  RestitutionMap& operator=(const RestitutionMap&) = delete;

  /// Whether the map tabulates the impact's peak force and duration (the continuous-time map
  /// of a normal law with `impact_smoothing_power`).
  [[nodiscard]] bool has_impact_shape() const {
    (void)first_coarse([](const Node&) { return true; });  // node 0
    return !std::isnan(coarse_[0].impact.peak_force);
  }
  /// The continuous-time impact's peak normal force over F_e(d0) at damping alpha (cubic
  /// interpolation, within 1e-5), alpha within the map's range; NaN without a shape.
  [[nodiscard]] double peak_force_at(double alpha) const { return shape_at(true, alpha); }
  /// Its contact duration over t0 (as peak_force_at; without tension ~1e-3 for alpha below
  /// ~0.1, where the end moves as alpha^(4/5)).
  [[nodiscard]] double duration_at(double alpha) const { return shape_at(false, alpha); }

  /// The smallest CoR the map reaches (below it the damping would have to grow without bound).
  /// Computes all the coarse nodes.
  [[nodiscard]] double min_restitution() const {
    (void)first_coarse([](const Node&) { return false; });
    return std::exp(coarse_[coarse_count() - 1].log_e);
  }

  /// alpha that delivers restitution e, e in [min_restitution(), 1].
  [[nodiscard]] double alpha(double restitution) const {
    const auto out_of_range = [&] {
      require_in("restitution", restitution, min_restitution(), bound::closed, 1.0, bound::closed);
    };
    if (!(restitution > 0 && restitution <= 1)) out_of_range();  // throws
    const double x = std::log(restitution);
    int c = first_coarse([x](const Node& n) { return n.log_e <= x; });
    if (c < 0) {  // below the last node: only e = min_restitution() itself (x rounds below)
      out_of_range();
      c = coarse_count() - 1;
    }
    if (coarse_count() < 2) return 0.0;  // a map without damped nodes: e = 1 only
    const Table& s = segment(std::max(c, 1));
    // log_e decreases with the index; x in [log_e[k], log_e[k - 1]].
    const auto it = std::lower_bound(s.log_e.begin(), s.log_e.end(), x, std::greater<>());
    const std::size_t k = std::clamp<std::size_t>(std::size_t(it - s.log_e.begin()), 1,
                                                  s.log_e.size() - 1);
    return hermite(s.log_e, s.alpha, s.slope, k - 1, x);
  }

  /// The CoR that damping alpha delivers (interpolated from the table, for reports).
  [[nodiscard]] double restitution(double alpha) const {
    if (!(alpha > 0)) return 1.0;
    const int c = first_coarse([alpha](const Node& n) { return n.alpha >= alpha; });
    if (c < 0) return min_restitution();
    const Table& s = segment(c);  // c >= 1: node 0 is alpha = 0
    const std::size_t j = std::size_t(std::lower_bound(s.alpha.begin(), s.alpha.end(), alpha) -
                                      s.alpha.begin()),
                      i = j - 1;
    const double t = (alpha - s.alpha[i]) / (s.alpha[j] - s.alpha[i]);
    return std::exp(s.log_e[i] + t * (s.log_e[j] - s.log_e[i]));
  }

  /// How many impacts the map has computed so far (each a node; for tests and reports).
  [[nodiscard]] long impacts_computed() const noexcept {
    return impacts_computed_.load(std::memory_order_relaxed);
  }

  /// One map per (law, tension rule, steps), shared, thread-safe.
  template <class Normal>
  static const RestitutionMap& cached(bool no_tension, int steps_per_contact) {
    static std::mutex mutex;
    static std::map<std::pair<bool, int>, std::unique_ptr<RestitutionMap>> maps;
    std::lock_guard lock(mutex);
    auto& slot = maps[{no_tension, steps_per_contact}];
    if (!slot) slot = create<Normal>(no_tension, steps_per_contact);
    return *slot;
  }

private:
  using ImpactFunction = ContinuousImpact (*)(double alpha, bool no_tension, int steps);
  struct Node {
    double alpha, log_e;
    ContinuousImpact impact;
  };
  /// Nodes (alpha increasing) with their interpolation slopes: a window of the table, or the
  /// segment of it between two coarse nodes.
  struct Table {
    std::vector<double> log_e, alpha, slope;
    std::vector<double> peak, duration, peak_slope, duration_slope;  // with a shape only
    void push(const Node& node, bool shaped) {
      alpha.push_back(node.alpha);
      log_e.push_back(node.log_e);
      if (shaped) {
        peak.push_back(node.impact.peak_force);
        duration.push_back(node.impact.duration);
      }
    }
    /// The slopes of every node; those of a window's ends are right only where the window
    /// ends the whole table.
    void finish() {
      const std::size_t n = log_e.size();
      std::vector<double> secant(n - 1);
      for (std::size_t i = 0; i + 1 < n; ++i)
        secant[i] = (alpha[i + 1] - alpha[i]) / (log_e[i + 1] - log_e[i]);
      slope.assign(n, 0.0);
      slope[0] = secant[0];
      slope[n - 1] = secant[n - 2];
      for (std::size_t i = 1; i + 1 < n; ++i)  // Fritsch-Carlson: monotone, no overshoot
        slope[i] = secant[i - 1] * secant[i] <= 0
                       ? 0.0
                       : 2.0 / (1.0 / secant[i - 1] + 1.0 / secant[i]);
      peak_slope = parabola_slopes(alpha, peak);
      duration_slope = parabola_slopes(alpha, duration);
    }
    /// Nodes [begin, end) with their slopes.
    Table slice(std::size_t begin, std::size_t end) const {
      const auto cut = [&](const std::vector<double>& v) {
        return v.empty() ? v : std::vector<double>(v.begin() + begin, v.begin() + end);
      };
      return {cut(log_e), cut(alpha), cut(slope), cut(peak), cut(duration), cut(peak_slope),
              cut(duration_slope)};
    }
  };
  static constexpr int coarse_intervals = 64;

  RestitutionMap(ImpactFunction impact, bool no_tension, int steps_per_contact)
      : impact_(impact), no_tension_(no_tension), steps_per_contact_(steps_per_contact),
        // The continuous-time map serves dt-sampled contacts, whose CoR the scheme misses by
        // percents, so it takes a coarser table: for Hertz its inverse delivers the CoR asked
        // for within 2e-5 relative with tension and 6.4e-5 without (e = 0.005 to 0.9999; the
        // interpolation's error, continuous_rebound's own is ~1e-10); 0.02 would give 4e-6
        // from about twice the nodes. The discrete maps stay fine: their CoR is the exact claim.
        max_step_log_e_(steps_per_contact > 0 ? 0.01 : 0.05) {}

  template <class Normal>
  static ContinuousImpact impact_of(double alpha, bool no_tension, int steps_per_contact) {
    constexpr double unknown = std::numeric_limits<double>::quiet_NaN();
    if (steps_per_contact > 0)
      return {dimensionless_rebound<Normal>(alpha, no_tension, steps_per_contact), unknown,
              unknown};
    if constexpr (requires { Normal::impact_smoothing_power; }) {
      return continuous_impact<Normal>(alpha, no_tension);
    } else {
      // Continuous time for a law without smooth variables: the scheme's CoR error is first
      // order in the step (the force law is not smooth at touch), so e(N) + (e(N) - e(N/2))
      // removes it.
      const double fine = dimensionless_rebound<Normal>(alpha, no_tension, 2048);
      const double coarse = dimensionless_rebound<Normal>(alpha, no_tension, 1024);
      return {2 * fine - coarse, unknown, unknown};
    }
  }
  ContinuousImpact impact(double alpha) const {
    impacts_computed_.fetch_add(1, std::memory_order_relaxed);
    return impact_(alpha, no_tension_, steps_per_contact_);
  }
  static bool valid(double e) { return e > 0 && std::isfinite(e); }

  /// The coarse nodes known so far (published with release order, after they are written).
  int coarse_count() const noexcept { return coarse_state_.load(std::memory_order_acquire) >> 1; }
  /// The first coarse node at which `reached` holds (false, then true along the nodes), taking
  /// the nodes known and computing more while it has not; -1 if the nodes end first.
  template <class Reached>
  int first_coarse(Reached reached) const {
    for (;;) {
      const int state = coarse_state_.load(std::memory_order_acquire), n = state >> 1;
      int lo = 0, hi = n;
      while (lo < hi) {
        const int mid = (lo + hi) / 2;
        if (reached(coarse_[mid])) hi = mid;
        else lo = mid + 1;
      }
      if (lo < n) return lo;
      if (state & 1) return -1;
      std::lock_guard lock(mutex_);
      extend_coarse_locked();
    }
  }
  /// With the lock: the next coarse node, or the end of them (state = 2 count + ended).
  void extend_coarse_locked() const {
    const int state = coarse_state_.load(std::memory_order_relaxed), j = state >> 1;
    if (state & 1) return;
    const auto publish = [&](int count, bool ended) {
      coarse_state_.store(2 * count + int(ended), std::memory_order_release);
    };
    if (j == 0) {
      coarse_[0] = {0.0, 0.0, impact(0.0)};
      return publish(1, false);
    }
    const double u_max = std::log1p(60.0);
    const double alpha = std::expm1(u_max * j / coarse_intervals);
    const ContinuousImpact im = impact(alpha);
    if (!valid(im.rebound)) return publish(j, true);
    const double l = std::log(im.rebound);
    if (l >= coarse_[j - 1].log_e) return publish(j, true);  // monotone part only
    coarse_[j] = {alpha, l, im};
    publish(j + 1, im.rebound < smallest_restitution || j == coarse_intervals);
  }
  /// With the lock: the nodes that refine coarse interval c (between nodes c - 1 and c).
  const std::vector<Node>& refined_locked(int c) const {
    if (refined_done_[c]) return refined_[c];
    std::vector<Node> found;
    auto refine = [&](auto&& self, double a0, double l0, double a1, double l1, int depth) -> void {
      if (depth == 0 || std::abs(l1 - l0) <= max_step_log_e_) return;
      if (std::max(l0, l1) < std::log(smallest_restitution)) return;  // below the useful range
      const double am = 0.5 * (a0 + a1);
      const ContinuousImpact im = impact(am);
      if (!valid(im.rebound)) return;
      const double lm = std::log(im.rebound);
      self(self, a0, l0, am, lm, depth - 1);
      found.push_back({am, lm, im});
      self(self, am, lm, a1, l1, depth - 1);
    };
    const Node &left = coarse_[c - 1], &right = coarse_[c];
    refine(refine, left.alpha, left.log_e, right.alpha, right.log_e, 24);
    // ln e strictly decreasing between the two coarse nodes: a scheme whose e(alpha) is not
    // monotone (the linear law's at a few dozen steps with tension) loses the nodes out of order.
    double last = left.log_e;
    for (const Node& node : found)
      if (node.log_e < last && node.log_e > right.log_e) {
        refined_[c].push_back(node);
        last = node.log_e;
      }
    refined_done_[c] = true;
    return refined_[c];
  }
  /// Coarse interval c (1 <= c < coarse_count()) with its slopes, which also depend on the
  /// nodes next to it: computed from a window over intervals c - 1 to c + 1.
  const Table& segment(int c) const {
    if (segment_ready_[c].load(std::memory_order_acquire)) return segment_[c];
    std::lock_guard lock(mutex_);
    if (segment_ready_[c].load(std::memory_order_relaxed)) return segment_[c];
    while (coarse_count() <= c + 1 && !(coarse_state_.load(std::memory_order_relaxed) & 1))
      extend_coarse_locked();
    const bool shaped = !std::isnan(coarse_[0].impact.peak_force);
    const int first = std::max(c - 1, 1), last = std::min(c + 1, coarse_count() - 1);
    Table window;
    std::size_t begin = 0, end = 0;
    window.push(coarse_[first - 1], shaped);
    for (int k = first; k <= last; ++k) {
      if (k == c) begin = window.alpha.size() - 1;
      for (const Node& node : refined_locked(k)) window.push(node, shaped);
      window.push(coarse_[k], shaped);
      if (k == c) end = window.alpha.size();
    }
    window.finish();
    segment_[c] = window.slice(begin, end);
    segment_ready_[c].store(true, std::memory_order_release);
    return segment_[c];
  }

  /// At each node, the slope of the parabola through it and its neighbours (one-sided at the
  /// ends): third-order cubic Hermite interpolation of a smooth, not necessarily monotone y(x).
  static std::vector<double> parabola_slopes(const std::vector<double>& x,
                                             const std::vector<double>& y) {
    const std::size_t n = y.size();
    if (n < 3) return std::vector<double>(n, n == 2 ? (y[1] - y[0]) / (x[1] - x[0]) : 0.0);
    std::vector<double> slope(n);
    const auto secant = [&](std::size_t i) { return (y[i + 1] - y[i]) / (x[i + 1] - x[i]); };
    const auto width = [&](std::size_t i) { return x[i + 1] - x[i]; };
    for (std::size_t i = 1; i + 1 < n; ++i)
      slope[i] = (width(i) * secant(i - 1) + width(i - 1) * secant(i)) / (width(i - 1) + width(i));
    slope[0] = secant(0) - width(0) * (secant(1) - secant(0)) / (width(0) + width(1));
    slope[n - 1] = secant(n - 2) + width(n - 2) * (secant(n - 2) - secant(n - 3)) /
                                       (width(n - 3) + width(n - 2));
    return slope;
  }
  /// Cubic Hermite interpolation of y at xq on the interval [x[i], x[i + 1]].
  static double hermite(const std::vector<double>& x, const std::vector<double>& y,
                        const std::vector<double>& slope, std::size_t i, double xq) {
    const std::size_t j = i + 1;
    const double x0 = x[i], x1 = x[j], dx = x1 - x0;
    const double t = (xq - x0) / dx;
    const double h00 = (1 + 2 * t) * (1 - t) * (1 - t), h10 = t * (1 - t) * (1 - t);
    const double h01 = t * t * (3 - 2 * t), h11 = t * t * (t - 1);
    return h00 * y[i] + h10 * dx * slope[i] + h01 * y[j] + h11 * dx * slope[j];
  }
  /// The peak force (or the duration) at alpha in [0, the last node's alpha]; NaN elsewhere
  /// and without a shape.
  double shape_at(bool peak, double alpha) const {
    constexpr double unknown = std::numeric_limits<double>::quiet_NaN();
    if (!has_impact_shape() || !(alpha >= 0)) return unknown;
    int c = first_coarse([alpha](const Node& n) { return n.alpha > alpha; });
    if (c < 0) {  // alpha at or beyond the last node
      c = coarse_count() - 1;
      if (!(alpha <= coarse_[c].alpha)) return unknown;
    }
    if (coarse_count() < 2) return unknown;
    const Table& s = segment(std::max(c, 1));
    const std::size_t k = std::size_t(std::upper_bound(s.alpha.begin(), s.alpha.end(), alpha) -
                                      s.alpha.begin());
    const std::size_t i = std::min(k, s.alpha.size() - 1) - 1;
    return peak ? hermite(s.alpha, s.peak, s.peak_slope, i, alpha)
                : hermite(s.alpha, s.duration, s.duration_slope, i, alpha);
  }

  ImpactFunction impact_;
  bool no_tension_;
  int steps_per_contact_;
  double max_step_log_e_;
  mutable std::mutex mutex_;  // held while nodes are computed
  mutable std::atomic<int> coarse_state_{0};  // 2 * (coarse nodes known) + (no more to come)
  mutable std::array<Node, coarse_intervals + 1> coarse_{};
  mutable std::array<std::vector<Node>, coarse_intervals + 1> refined_{};  // with the lock
  mutable std::array<bool, coarse_intervals + 1> refined_done_{};         // with the lock
  mutable std::array<Table, coarse_intervals + 1> segment_{};
  mutable std::array<std::atomic<bool>, coarse_intervals + 1> segment_ready_{};
  mutable std::atomic<long> impacts_computed_{0};
};

}  // namespace peendem

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC pop_options
#endif
