// peendem/observe/impact_csv_stream.hpp: the impact log written as the run goes, so a run that
// is killed or stopped by a guard keeps every impact up to its last flush; and the reader of
// such a file. SI units (s, m, m/s, N, J); angles in degrees.
//
// Format: exactly ImpactLog::write_csv's (header line, one line per shot-target impact in the
// order the episodes ended, shortest round-trip numbers), so a finished streamed file is
// byte-identical to ImpactLog::write_csv of the same run.
//
// Crash safety. The header is written and flushed at construction. Rows are formatted into a
// buffer and handed to the stream in one write, then flushed, every `rows_per_flush` rows and at
// flush() (Simulation::run() calls it when a step throws; the destructor calls it too). Every
// row ends with '\n' and the file only grows, so the only line a killed process can leave
// incomplete is the last one, and it is exactly the line without a final '\n':
// read_impact_csv drops it (even if what is there would parse: a number may be cut short).
// A flush reaches the operating system (survives the process being killed), not the disk: it
// does not fsync, so power loss is not covered.
#pragma once

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <optional>
#include <ostream>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "peendem/core/detail/read_file.hpp"
#include "peendem/core/error.hpp"
#include "peendem/observe/events.hpp"
#include "peendem/observe/impact_log.hpp"

namespace peendem {

/// Observer: each shot-target impact as one CSV row, flushed every `rows_per_flush` rows.
template <class T = double>
class ImpactCsvStream {
public:
  /// Writes to `out` (which must outlive the observer). rows_per_flush >= 1.
  explicit ImpactCsvStream(std::ostream& out, std::size_t rows_per_flush = 64)
      : state_(std::make_unique<State>()) {
    state_->out = &out;
    start(rows_per_flush);
  }

  /// Creates (truncates) `file`; throws peendem::invalid_argument naming "file" if it cannot.
  explicit ImpactCsvStream(const std::filesystem::path& file, std::size_t rows_per_flush = 64)
      : state_(std::make_unique<State>()) {
    state_->file.open(file, std::ios::binary | std::ios::trunc);
    if (!state_->file)
      throw invalid_argument("file", "file = " + file.string() + " cannot be opened for writing");
    state_->out = &state_->file;
    state_->name = file.string();
    start(rows_per_flush);
  }

  ImpactCsvStream(ImpactCsvStream&&) noexcept = default;
  ImpactCsvStream& operator=(ImpactCsvStream&& other) noexcept {
    if (this != &other) {
      flush();
      state_ = std::move(other.state_);
    }
    return *this;
  }
  ~ImpactCsvStream() { flush(); }

  /// Throws std::runtime_error if the stream fails at a periodic flush (disk full, closed pipe).
  void on_target_impact(const TargetImpact<T>& impact) {
    State& s = *state_;
    ImpactLog<T>::write_csv_row(s.pending, impact);
    ++s.rows;
    if (++s.pending_rows >= s.rows_per_flush && !flush())
      throw std::runtime_error("impact csv: writing " + s.name + " failed after " +
                               std::to_string(s.rows_flushed) + " rows");
  }

  /// Hands the buffered rows to the stream and flushes it; false if the stream has failed.
  /// Never throws, so it is safe while another exception is on its way out of run().
  bool flush() noexcept {
    if (!state_) return true;
    State& s = *state_;
    try {
      if (s.pending_rows > 0) {
        const std::string text = std::move(s.pending).str();
        s.pending.str(std::string());
        s.out->write(text.data(), std::streamsize(text.size()));
        s.rows_flushed += s.pending_rows;
        s.pending_rows = 0;
      }
      s.out->flush();
      return bool(*s.out);
    } catch (...) {
      return false;
    }
  }

  /// Rows received, and of those, the ones handed to the stream and flushed.
  [[nodiscard]] std::size_t rows() const noexcept { return state_ ? state_->rows : 0; }
  [[nodiscard]] std::size_t rows_flushed() const noexcept {
    return state_ ? state_->rows_flushed : 0;
  }
  [[nodiscard]] std::size_t rows_per_flush() const noexcept {
    return state_ ? state_->rows_per_flush : 0;
  }

private:
  struct State {
    std::ofstream file;  // only when the observer opened the file itself
    std::ostream* out = nullptr;
    std::string name = "stream";
    std::ostringstream pending;
    std::size_t rows_per_flush = 64, pending_rows = 0, rows = 0, rows_flushed = 0;
  };

  void start(std::size_t rows_per_flush) {
    require_in("rows_per_flush", rows_per_flush, std::size_t(1), bound::closed,
               std::size_t(1) << 30, bound::closed);
    state_->rows_per_flush = rows_per_flush;
    *state_->out << ImpactLog<T>::csv_header() << '\n';
    state_->out->flush();
  }

  // Behind a pointer: moving the observer (into the Simulation) keeps the stream's address.
  std::unique_ptr<State> state_;
};

/// What read_impact_csv found.
template <class T = double>
struct ImpactCsvContents {
  std::vector<TargetImpact<T>> records;
  bool has_header = false;        ///< false: the file ended before a complete header line
  bool dropped_torn_line = false;  ///< the last line had no '\n' and was not read
};

namespace detail {

template <class V>
bool parse_field(std::string_view field, V& value) {
  const char* end = field.data() + field.size();
  // from_chars takes no '+' and no leading space, as to_chars writes none.
  const auto result = std::from_chars(field.data(), end, value);
  return result.ec == std::errc() && result.ptr == end;
}

/// One complete row into `r`; false if it does not have the 21 columns of numbers.
template <class T>
bool parse_impact_row(std::string_view line, TargetImpact<T>& r) {
  std::string_view fields[21];
  std::size_t count = 0;
  for (std::size_t begin = 0;;) {
    const std::size_t comma = line.find(',', begin);
    if (count == 21) return false;
    fields[count++] = line.substr(begin, comma == std::string_view::npos ? comma : comma - begin);
    if (comma == std::string_view::npos) break;
    begin = comma + 1;
  }
  if (count != 21) return false;
  T* const reals[] = {&r.time,
                      &r.point.x(),
                      &r.point.y(),
                      &r.point.z(),
                      &r.velocity.x(),
                      &r.velocity.y(),
                      &r.velocity.z(),
                      &r.impact_speed,
                      &r.normal_speed,
                      &r.tangential_speed,
                      &r.impact_angle,
                      &r.peak_normal_force};
  T* const rest[] = {&r.normal_restitution,     &r.tangential_restitution,
                     &r.duration,               &r.energy_loss,
                     &r.rebound_velocity.x(),   &r.rebound_velocity.y(),
                     &r.rebound_velocity.z()};
  bool ok = parse_field(fields[0], r.shot_id);
  for (std::size_t k = 0; k < 12; ++k) ok = ok && parse_field(fields[1 + k], *reals[k]);
  ok = ok && parse_field(fields[13], r.spot_count);
  for (std::size_t k = 0; k < 7; ++k) ok = ok && parse_field(fields[14 + k], *rest[k]);
  return ok;
}

}  // namespace detail

/// Reads an impact CSV (ImpactLog::write_csv or ImpactCsvStream). A last line without '\n' is
/// dropped (a row cut off by a killed run). Throws peendem::invalid_argument naming
/// "impact_csv" on a wrong header or a complete line that is not a row.
template <class T = double>
ImpactCsvContents<T> read_impact_csv(std::istream& in, std::string_view source = "impact csv") {
  const std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  ImpactCsvContents<T> contents;
  std::size_t begin = 0, line_number = 0;
  for (;;) {
    const std::size_t end = text.find('\n', begin);
    if (end == std::string::npos) {
      contents.dropped_torn_line = begin < text.size();
      break;
    }
    const std::string_view line(text.data() + begin, end - begin);
    begin = end + 1;
    ++line_number;
    const auto where = [&] { return std::string(source) + ":" + std::to_string(line_number); };
    if (line_number == 1) {
      if (line != ImpactLog<T>::csv_header())
        throw invalid_argument("impact_csv", "impact_csv " + where() +
                                                 ": the header is not the impact log's");
      contents.has_header = true;
      continue;
    }
    TargetImpact<T> r;
    if (!detail::parse_impact_row(line, r))
      throw invalid_argument("impact_csv", "impact_csv " + where() +
                                               ": not a row of 21 numbers: '" +
                                               std::string(line.substr(0, 200)) + "'");
    contents.records.push_back(r);
  }
  return contents;
}

/// read_impact_csv of a file; throws peendem::invalid_argument naming "file" if it cannot be
/// opened (or is a directory) or a read fails, with the path and the reason.
template <class T = double>
ImpactCsvContents<T> read_impact_csv_file(const std::filesystem::path& file) {
  std::string reason;
  std::optional<std::ifstream> in = detail::open_input_file(file, reason);
  if (!in) throw invalid_argument("file", "file = " + file.string() + ": " + reason);
  ImpactCsvContents<T> contents = read_impact_csv<T>(*in, file.string());
  if (in->bad()) throw invalid_argument("file", "file = " + file.string() + ": reading failed");
  return contents;
}

}  // namespace peendem
