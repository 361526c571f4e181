// peendem/observe/speed_windows.hpp: the distribution of v_imp / v_i in consecutive windows of
// impacts, and when it stops changing (the paper sees a steady state after ~4000 impacts).
// Dimensionless (speed ratios); counts of impacts.
//
// Impacts are grouped in order into windows of `window` impacts. For each full window the mean
// ratio and a histogram over [0, histogram_top) in `bins` equal bins (ratios beyond go to the
// last bin) are kept. Steady state: the first full window k >= 1 + confirm such that the means
// of windows k - confirm .. k each differ from the window before them by at most
// `tolerance` (relative); the steady-state impact number is the count of impacts up to the end
// of window k - confirm, where the mean stopped moving. The criterion is ours (the paper does
// not define one); a stream whose mean drifts by less than the tolerance per window is
// reported as steady.
#pragma once

#include <cmath>
#include <cstddef>
#include <optional>
#include <vector>

#include "peendem/core/error.hpp"
#include "peendem/observe/events.hpp"

namespace peendem {

template <class T = double>
class ImpactSpeedWindows {
public:
  struct Window {
    T mean_ratio = T(0);
    std::vector<std::size_t> histogram;
    template <class Archive>
    void checkpoint(Archive& a) {
      a(mean_ratio);
      a(histogram);
    }
  };

  /// initial_speed v_i > 0 (m/s); window >= 1 impacts; bins >= 1; histogram_top > 0;
  /// tolerance >= 0; confirm >= 1 windows.
  explicit ImpactSpeedWindows(T initial_speed, std::size_t window = 500, std::size_t bins = 11,
                              T histogram_top = T(1.1), T tolerance = T(0.02),
                              std::size_t confirm = 2)
      : initial_speed_(initial_speed),
        window_(window),
        bins_(bins),
        top_(histogram_top),
        tolerance_(tolerance),
        confirm_(confirm) {
    require_positive("initial_speed", initial_speed);
    require_positive("window", double(window));
    require_positive("bins", double(bins));
    require_positive("histogram_top", histogram_top);
    require_non_negative("tolerance", tolerance);
    require_positive("confirm", double(confirm));
    current_.histogram.assign(bins_, 0);
  }

  void on_target_impact(const TargetImpact<T>& impact) {
    const T ratio = impact.impact_speed / initial_speed_;
    sum_ += ratio;
    const T position = ratio / top_ * T(bins_);
    std::size_t bin = position > T(0) ? std::size_t(position) : 0;
    if (!(position < T(bins_))) bin = bins_ - 1;
    ++current_.histogram[bin];
    if (++in_window_ < window_) return;
    current_.mean_ratio = sum_ / T(window_);
    windows_.push_back(current_);
    current_.histogram.assign(bins_, 0);
    sum_ = T(0);
    in_window_ = 0;
    detect();
  }

  [[nodiscard]] const std::vector<Window>& windows() const noexcept { return windows_; }
  /// Impact number where the steady state began; empty until detected.
  [[nodiscard]] std::optional<std::size_t> steady_state_impact_number() const noexcept {
    return steady_;
  }

private:
  void detect() {
    if (steady_) return;
    const std::size_t k = windows_.size() - 1;
    if (k < confirm_) return;
    for (std::size_t w = k + 1 - confirm_; w <= k; ++w) {
      const T before = windows_[w - 1].mean_ratio;
      if (!(std::abs(windows_[w].mean_ratio - before) <= tolerance_ * std::abs(before))) return;
    }
    steady_ = (k + 1 - confirm_) * window_;
  }

public:
  /// Checkpoint state (io/checkpoint.hpp).
  template <class Archive>
  void checkpoint(Archive& a) {
    a(current_);
    a(windows_);
    a(sum_);
    a(in_window_);
    a(steady_);
  }

private:
  T initial_speed_;
  std::size_t window_, bins_;
  T top_, tolerance_;
  std::size_t confirm_;
  Window current_;
  std::vector<Window> windows_;
  T sum_ = T(0);
  std::size_t in_window_ = 0;
  std::optional<std::size_t> steady_;
};

}  // namespace peendem
