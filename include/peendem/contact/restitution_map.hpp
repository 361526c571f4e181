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
class RestitutionMap {
public:
  static constexpr double smallest_restitution = 2e-3;

  template <class Normal>
  static RestitutionMap build(bool no_tension, int steps_per_contact) {
    RestitutionMap m;
    constexpr double unknown = std::numeric_limits<double>::quiet_NaN();
    auto impact = [&](double alpha) -> ContinuousImpact {
      if (steps_per_contact > 0)
        return {dimensionless_rebound<Normal>(alpha, no_tension, steps_per_contact), unknown,
                unknown};
      if constexpr (requires { Normal::impact_smoothing_power; })
        return continuous_impact<Normal>(alpha, no_tension);
      // Continuous time for a law without smooth variables: the scheme's CoR error is first
      // order in the step (the force law is not smooth at touch), so e(N) + (e(N) - e(N/2))
      // removes it.
      const double fine = dimensionless_rebound<Normal>(alpha, no_tension, 2048);
      const double coarse = dimensionless_rebound<Normal>(alpha, no_tension, 1024);
      return {2 * fine - coarse, unknown, unknown};
    };
    // Coarse nodes alpha = expm1(u), u uniform, then bisection wherever ln e changes by more
    // than max_step_log_e between neighbours: e(alpha) steepens without bound where the
    // damping approaches the value at which the rebound vanishes.
    const int coarse_nodes = 64;
    // The continuous-time map serves dt-sampled contacts, whose CoR the scheme misses by
    // percents, so it takes a coarser table: for Hertz its inverse delivers the CoR asked for
    // within 2e-5 relative with tension and 6.4e-5 without (e = 0.005 to 0.9999; the
    // interpolation's error, continuous_rebound's own is ~1e-10), and each builds in 5-7 ms
    // with its peak forces and durations (0.02 would give 4e-6 in about twice that). The
    // discrete maps stay fine: their CoR is the exact claim.
    const double u_max = std::log1p(60.0);
    const double max_step_log_e = steps_per_contact > 0 ? 0.01 : 0.05;
    struct Node {
      double alpha, log_e;
      ContinuousImpact impact;
    };
    std::vector<Node> nodes;  // alpha increasing
    auto valid = [](double e) { return e > 0 && std::isfinite(e); };
    auto refine = [&](auto&& self, double a0, double l0, double a1, double l1, int depth) -> void {
      if (depth == 0 || std::abs(l1 - l0) <= max_step_log_e) return;
      if (std::max(l0, l1) < std::log(smallest_restitution)) return;  // below the useful range
      const double am = 0.5 * (a0 + a1);
      const ContinuousImpact im = impact(am);
      if (!valid(im.rebound)) return;
      const double lm = std::log(im.rebound);
      self(self, a0, l0, am, lm, depth - 1);
      nodes.push_back({am, lm, im});
      self(self, am, lm, a1, l1, depth - 1);
    };
    nodes.push_back({0.0, 0.0, impact(0.0)});
    for (int j = 1; j <= coarse_nodes; ++j) {
      const double alpha = std::expm1(u_max * j / coarse_nodes);
      const ContinuousImpact im = impact(alpha);
      if (!valid(im.rebound)) break;
      const double l = std::log(im.rebound);
      if (l >= nodes.back().log_e) break;  // monotone part only
      const double a0 = nodes.back().alpha, l0 = nodes.back().log_e;
      refine(refine, a0, l0, alpha, l, 24);
      nodes.push_back({alpha, l, im});
      if (im.rebound < smallest_restitution) break;
    }
    const bool shaped = !std::isnan(nodes.front().impact.peak_force);
    for (const Node& node : nodes) {
      if (!m.log_e_.empty() && node.log_e >= m.log_e_.back()) continue;  // strictly monotone
      m.alpha_.push_back(node.alpha);
      m.log_e_.push_back(node.log_e);
      if (shaped) {
        m.peak_.push_back(node.impact.peak_force);
        m.duration_.push_back(node.impact.duration);
      }
    }
    m.finish();
    return m;
  }

  /// Whether the map tabulates the impact's peak force and duration (the continuous-time map
  /// of a normal law with `impact_smoothing_power`).
  [[nodiscard]] bool has_impact_shape() const noexcept { return !peak_.empty(); }
  /// The continuous-time impact's peak normal force over F_e(d0) at damping alpha (cubic
  /// interpolation, within 1e-5), alpha within the map's range; NaN without a shape.
  [[nodiscard]] double peak_force_at(double alpha) const { return shape_at(peak_, peak_slope_, alpha); }
  /// Its contact duration over t0 (as peak_force_at; without tension ~1e-3 for alpha below
  /// ~0.1, where the end moves as alpha^(4/5)).
  [[nodiscard]] double duration_at(double alpha) const {
    return shape_at(duration_, duration_slope_, alpha);
  }

  /// The smallest CoR the map reaches (below it the damping would have to grow without bound).
  [[nodiscard]] double min_restitution() const { return std::exp(log_e_.back()); }

  /// alpha that delivers restitution e, e in [min_restitution(), 1].
  [[nodiscard]] double alpha(double restitution) const {
    require_in("restitution", restitution, min_restitution(), bound::closed, 1.0, bound::closed);
    const double x = std::log(restitution);
    // log_e_ decreases with the index.
    auto it = std::lower_bound(log_e_.begin(), log_e_.end(), x, std::greater<>());
    std::size_t j = std::clamp<std::size_t>(static_cast<std::size_t>(it - log_e_.begin()), 1,
                                            log_e_.size() - 1);
    const std::size_t i = j - 1;  // x in [log_e_[j], log_e_[i]]
    return hermite(log_e_, alpha_, slope_, i, x);
  }

  /// The CoR that damping alpha delivers (interpolated from the table, for reports).
  [[nodiscard]] double restitution(double alpha) const {
    auto it = std::lower_bound(alpha_.begin(), alpha_.end(), alpha);
    if (it == alpha_.begin()) return 1.0;
    if (it == alpha_.end()) return min_restitution();
    const std::size_t j = it - alpha_.begin(), i = j - 1;
    const double t = (alpha - alpha_[i]) / (alpha_[j] - alpha_[i]);
    return std::exp(log_e_[i] + t * (log_e_[j] - log_e_[i]));
  }

  /// One map per (law, tension rule, steps), built on first use, shared, thread-safe.
  template <class Normal>
  static const RestitutionMap& cached(bool no_tension, int steps_per_contact) {
    static std::mutex mutex;
    static std::map<std::pair<bool, int>, std::unique_ptr<RestitutionMap>> maps;
    std::lock_guard lock(mutex);
    auto& slot = maps[{no_tension, steps_per_contact}];
    if (!slot) slot = std::make_unique<RestitutionMap>(build<Normal>(no_tension, steps_per_contact));
    return *slot;
  }

private:
  void finish() {
    const std::size_t n = log_e_.size();
    std::vector<double> secant(n - 1);
    for (std::size_t i = 0; i + 1 < n; ++i)
      secant[i] = (alpha_[i + 1] - alpha_[i]) / (log_e_[i + 1] - log_e_[i]);
    slope_.assign(n, 0.0);
    slope_[0] = secant[0];
    slope_[n - 1] = secant[n - 2];
    for (std::size_t i = 1; i + 1 < n; ++i)  // Fritsch-Carlson: monotone, no overshoot
      slope_[i] = secant[i - 1] * secant[i] <= 0
                      ? 0.0
                      : 2.0 / (1.0 / secant[i - 1] + 1.0 / secant[i]);
    peak_slope_ = parabola_slopes(alpha_, peak_);
    duration_slope_ = parabola_slopes(alpha_, duration_);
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
  double shape_at(const std::vector<double>& values, const std::vector<double>& slopes,
                  double alpha) const {
    if (values.empty() || !(alpha >= alpha_.front() && alpha <= alpha_.back()))
      return std::numeric_limits<double>::quiet_NaN();
    const auto it = std::upper_bound(alpha_.begin(), alpha_.end(), alpha);
    const std::size_t i = std::min<std::size_t>(std::size_t(it - alpha_.begin()), alpha_.size() - 1) - 1;
    return hermite(alpha_, values, slopes, i, alpha);
  }
  std::vector<double> log_e_, alpha_, slope_;
  std::vector<double> peak_, duration_, peak_slope_, duration_slope_;  // with a shape only
};

}  // namespace peendem

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC pop_options
#endif
