// peendem/observe/impact_log.hpp: the record of every shot-target impact, one row per contact
// episode, in the order the episodes ended. SI units (s, m, m/s, N, J); angles in degrees.
#pragma once

#include <charconv>
#include <cstddef>
#include <ostream>
#include <string>
#include <vector>

#include "peendem/core/detail/write_number.hpp"
#include "peendem/observe/events.hpp"

namespace peendem {

template <class T = double>
class ImpactLog {
public:
  void on_target_impact(const TargetImpact<T>& impact) { records_.push_back(impact); }
  /// Checkpoint state (io/checkpoint.hpp).
  template <class Archive>
  void checkpoint(Archive& a) {
    a(records_);
  }

  [[nodiscard]] const std::vector<TargetImpact<T>>& records() const noexcept { return records_; }
  [[nodiscard]] std::size_t size() const noexcept { return records_.size(); }
  void clear() { records_.clear(); }

  /// The CSV header line (no newline).
  static std::string csv_header() {
    return "shot_id,time_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,impact_speed_m_s,normal_speed_m_s,"
           "tangential_speed_m_s,impact_angle_deg,peak_normal_force_N,spot_count,"
           "normal_restitution,tangential_restitution,duration_s,energy_loss_J,"
           "rebound_vx_m_s,rebound_vy_m_s,rebound_vz_m_s";
  }

  /// Header line, then one line per impact; numbers in shortest round-trip form.
  void write_csv(std::ostream& out) const {
    out << csv_header() << '\n';
    for (const TargetImpact<T>& r : records_) write_csv_row(out, r);
  }

  /// One impact as a CSV line (with its newline), the columns of csv_header(). Shared with the
  /// streamed log (observe/impact_csv_stream.hpp), so both write the same bytes.
  static void write_csv_row(std::ostream& out, const TargetImpact<T>& r) {
    out << r.shot_id;
    const T values[] = {r.time,
                        r.point.x(),
                        r.point.y(),
                        r.point.z(),
                        r.velocity.x(),
                        r.velocity.y(),
                        r.velocity.z(),
                        r.impact_speed,
                        r.normal_speed,
                        r.tangential_speed,
                        r.impact_angle,
                        r.peak_normal_force};
    for (T v : values) out << ',', detail::write_number(out, v);
    out << ',' << r.spot_count;
    const T rest[] = {r.normal_restitution, r.tangential_restitution, r.duration,
                      r.energy_loss,        r.rebound_velocity.x(),   r.rebound_velocity.y(),
                      r.rebound_velocity.z()};
    for (T v : rest) out << ',', detail::write_number(out, v);
    out << '\n';
  }

private:
  std::vector<TargetImpact<T>> records_;
};

}  // namespace peendem
