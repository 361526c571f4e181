// Tests of observe/impact_csv_stream.hpp: the streamed log is byte-identical to
// ImpactLog::write_csv of the same run and is flushed every K rows; the reader gives back the
// exact records, drops a torn last line at every cut position and rejects what is not a log;
// a run stopped by a guard keeps every impact it recorded; and a run killed with SIGKILL leaves
// a file whose rows are complete and equal to the first rows of an uninterrupted run.
#include <doctest/doctest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "peendem/contact/contact_law.hpp"
#include "peendem/core/time_step.hpp"
#include "peendem/emit/circular_nozzle.hpp"
#include "peendem/observe/impact_csv_stream.hpp"
#include "peendem/observe/impact_log.hpp"
#include "peendem/observe/stability_guard.hpp"
#include "peendem/restitution/fixed.hpp"
#include "peendem/scene/simulation.hpp"
#include "peendem/spatial/cell_list.hpp"
#include "peendem/spatial/no_pairs.hpp"
#include "support/invalid_argument.hpp"

using namespace peendem;
using V3 = Eigen::Vector3d;

namespace {

#ifdef PEENDEM_SANITIZE
constexpr std::size_t scale_shots = 30;
#else
constexpr std::size_t scale_shots = 300;
#endif

constexpr double radius = 0.29e-3;

/// The paper's nozzle (100 m/s, 45 degrees) over the 30 mm cube, CoR 0.4, shot-shot 0.5.
SceneSettings<double> settings_for(const CircularNozzleParameters<double>& nozzle,
                                   std::size_t shots) {
  const CircularNozzle<double> probe(nozzle);
  SceneSettings<double> s;
  s.time_step = 0.2 * rayleigh_time_step(radius, Material<double>::steel());
  s.target = Box<double>(V3(-15e-3, -15e-3, -30e-3), V3(15e-3, 15e-3, 0));
  s.shot_target_friction = s.shot_shot_friction = 0.3;
  s.shot_limit = shots;
  const double margin = 0.5 * nozzle.inner_diameter + 2e-3;
  const V3 exit = probe.exit_point();
  s.domain_lower = V3(std::min(-15e-3, exit.x() - margin), std::min(-15e-3, exit.y() - margin),
                      -2 * radius);
  s.domain_upper = V3(std::max(15e-3, exit.x() + margin), std::max(15e-3, exit.y() + margin),
                      exit.z() + margin);
  return s;
}

CircularNozzleParameters<double> nozzle() {
  auto p = paper_nozzle_parameters<double>(100.0, 45.0);
  p.seed = 7;
  return p;
}

template <class... Observers>
auto paper_scene(std::size_t shots, Observers... observers) {
  return Simulation(settings_for(nozzle(), shots), HertzMindlinExact{},
                    FixedRestitution<double>(0.4), HashedCellList<double>(0.5e-3),
                    CircularNozzle<double>(nozzle()), std::move(observers)...);
}

std::string row_text(const TargetImpact<double>& r) {
  std::ostringstream out;
  ImpactLog<double>::write_csv_row(out, r);
  return out.str();
}

std::size_t count_lines(const std::string& text) {
  return std::size_t(std::count(text.begin(), text.end(), '\n'));
}

std::string file_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Sets a shot's velocity to NaN at one step (test-only; put it before the guard).
struct NanAtStep {
  std::uint64_t step = 0;
  template <class Sim>
  void on_step(const Sim& s) const {
    if (s.steps() != step || s.particles().empty()) return;
    const_cast<Sim&>(s).particles().velocity.set(
        0, V3(std::numeric_limits<double>::quiet_NaN(), 0, 0));
  }
};

}  // namespace

TEST_CASE("streamed rows are ImpactLog::write_csv's bytes, flushed every K rows") {
  std::ostringstream streamed;
  const std::size_t k = 7;
  auto sim = paper_scene(scale_shots, ImpactLog<double>{}, ImpactCsvStream<double>(streamed, k));
  CHECK(streamed.str() == ImpactLog<double>::csv_header() + "\n");  // header at once
  std::size_t checks = 0;
  sim.run({}, [&](const auto& s) {
    const auto& stream = s.template observer<ImpactCsvStream<double>>();
    const std::size_t n = s.template observer<ImpactLog<double>>().size();
    CHECK(stream.rows() == n);
    if (s.steps() % 101 != 0) return;
    // What reached the stream: the header and whole blocks of K rows, nothing more.
    CHECK(stream.rows_flushed() == n / k * k);
    CHECK(count_lines(streamed.str()) == 1 + n / k * k);
    ++checks;
  });
  CHECK(checks > 5);
  auto& stream = sim.observer<ImpactCsvStream<double>>();
  const auto& log = sim.observer<ImpactLog<double>>();
  REQUIRE(log.size() > scale_shots / 2);
  CHECK(stream.flush());
  CHECK(stream.rows_flushed() == log.size());
  std::ostringstream whole;
  log.write_csv(whole);
  CHECK(streamed.str() == whole.str());
  // Read back: the exact records (compared by their shortest round-trip text).
  std::istringstream in(whole.str());
  const auto contents = read_impact_csv<double>(in);
  CHECK(contents.has_header);
  CHECK(!contents.dropped_torn_line);
  REQUIRE(contents.records.size() == log.size());
  for (std::size_t i = 0; i < log.size(); ++i)
    CHECK(row_text(contents.records[i]) == row_text(log.records()[i]));
}

TEST_CASE("the reader drops a torn last line at every cut and keeps the complete rows") {
  auto sim = paper_scene(scale_shots / 3, ImpactLog<double>{});
  sim.run({});
  std::ostringstream whole;
  sim.observer<ImpactLog<double>>().write_csv(whole);
  const std::string text = whole.str();
  const auto& records = sim.observer<ImpactLog<double>>().records();
  REQUIRE(records.size() >= 5);
  // Every cut in the header and the first rows, then every 13th byte.
  const std::size_t dense = ImpactLog<double>::csv_header().size() + 3 * row_text(records[0]).size();
  std::size_t cuts = 0;
  for (std::size_t cut = 0; cut <= text.size(); cut += cut < dense ? 1 : 13) {
    const std::string prefix = text.substr(0, cut);
    std::istringstream in(prefix);
    const auto contents = read_impact_csv<double>(in);
    const std::size_t lines = count_lines(prefix);
    CHECK(contents.has_header == (lines >= 1));
    CHECK(contents.dropped_torn_line == (cut > 0 && prefix.back() != '\n'));
    REQUIRE(contents.records.size() == (lines > 0 ? lines - 1 : 0));
    for (std::size_t i = 0; i < contents.records.size(); ++i)
      CHECK(row_text(contents.records[i]) == row_text(records[i]));
    ++cuts;
  }
  CHECK(cuts > 100);
}

TEST_CASE("the reader rejects what is not an impact log, naming impact_csv; files name file") {
  using peendem_test::parameter_and_message_of;
  const std::string header = ImpactLog<double>::csv_header() + "\n";
  const auto read = [](const std::string& text) {
    return [text] {
      std::istringstream in(text);
      (void)read_impact_csv<double>(in, "t.csv");
    };
  };
  CHECK(parameter_and_message_of(read("a,b,c\n1,2,3\n")) ==
        "impact_csv|impact_csv t.csv:1: the header is not the impact log's");
  const std::string good = "1,0,0,0,0,0,0,-100,100,100,0,90,361,0,0.4,0.4,8e-07,0.003,0,0,40\n";
  CHECK(parameter_and_message_of(read(header + good)).empty());
  // A complete line that is not a row: too few columns, a word, trailing junk, a '+' sign.
  for (const std::string& bad :
       {std::string("1,0,0\n"), "x" + good, good.substr(0, good.size() - 1) + "z\n",
        std::string("1,+0,0,0,0,0,0,-100,100,100,0,90,361,0,0.4,0.4,8e-07,0.003,0,0,40\n"),
        good.substr(0, good.size() - 1) + ",5\n"}) {
    CAPTURE(bad);
    const std::string m = parameter_and_message_of(read(header + good + bad + good));
    CHECK(m.rfind("impact_csv|impact_csv t.csv:3: not a row of 21 numbers", 0) == 0);
  }
  CHECK(parameter_and_message_of([] {
          (void)read_impact_csv_file<double>("/nonexistent/dir/impacts.csv");
        }) == "file|file = /nonexistent/dir/impacts.csv: cannot open the file for reading");
  // A directory opens as a file and reads as an empty one: refused by name instead.
  const std::filesystem::path tmp = std::filesystem::temp_directory_path();
  CHECK(parameter_and_message_of([&] { (void)read_impact_csv_file<double>(tmp); }) ==
        "file|file = " + tmp.string() + ": is a directory, not a file");
  CHECK(peendem_test::parameter_of([] {
          ImpactCsvStream<double> s(std::filesystem::path("/nonexistent/dir/impacts.csv"));
        }) == "file");
  std::ostringstream sink;
  CHECK(peendem_test::parameter_of([&] { ImpactCsvStream<double> s(sink, 0); }) ==
        "rows_per_flush");
  // NaN and infinity (a shot removed in contact has a NaN rebound velocity) read back.
  std::istringstream in(header + "3,0,0,0,0,0,0,-100,100,100,0,90,361,0,0.4,0.4,8e-07,inf,nan,-nan,40\n");
  const auto c = read_impact_csv<double>(in);
  REQUIRE(c.records.size() == 1);
  CHECK(std::isinf(c.records[0].energy_loss));
  CHECK(std::isnan(c.records[0].rebound_velocity.x()));
  CHECK(std::isnan(c.records[0].rebound_velocity.y()));
}

TEST_CASE("a run stopped by a guard keeps every impact it recorded, flushed") {
  const auto path = std::filesystem::temp_directory_path() /
                    ("peendem_guard_stop_" + std::to_string(::getpid()) + ".csv");
  const std::uint64_t stop_step = 4000;
  auto sim = paper_scene(scale_shots, ImpactLog<double>{},
                         ImpactCsvStream<double>(path, /*rows_per_flush*/ 1000),
                         NanAtStep{stop_step}, DefaultStabilityGuard<double>{});
  std::string message;
  try {
    sim.run({});
  } catch (const simulation_error& e) {
    message = e.what();
  }
  CAPTURE(message);
  CHECK(message.find("'finite_state': shot ") != std::string::npos);
  CHECK(sim.steps() == stop_step);
  const auto& log = sim.observer<ImpactLog<double>>();
  REQUIRE(log.size() > 0);
  CHECK(log.size() < 1000);  // none of it was flushed by the row count
  const auto contents = read_impact_csv_file<double>(path);
  CHECK(!contents.dropped_torn_line);
  REQUIRE(contents.records.size() == log.size());
  for (std::size_t i = 0; i < log.size(); ++i)
    CHECK(row_text(contents.records[i]) == row_text(log.records()[i]));
  std::filesystem::remove(path);
}

TEST_CASE("a run killed with SIGKILL leaves complete rows, equal to an uninterrupted run's") {
  const auto path = std::filesystem::temp_directory_path() /
                    ("peendem_kill_" + std::to_string(::getpid()) + ".csv");
  std::filesystem::remove(path);
  const std::size_t k = 4;
#ifdef PEENDEM_SANITIZE
  const std::size_t wanted_rows = 4 * k;
#else
  const std::size_t wanted_rows = 25 * k;
#endif
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    // The child runs "forever" (a million shots) and is killed; after 60 s it gives up.
    int status = 2;
    try {
      auto sim = paper_scene(1000000, ImpactCsvStream<double>(path, k));
      const auto start = std::chrono::steady_clock::now();
      sim.run({}, [&](const auto& s) {
        return s.steps() % 1024 != 0 ||
               std::chrono::steady_clock::now() - start < std::chrono::seconds(60);
      });
      status = 1;
    } catch (...) {
      status = 3;
    }
    ::_exit(status);
  }
  // Parent: wait until the file holds the rows wanted, then kill the child mid-run.
  std::size_t seen = 0;
  const auto start = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - start < std::chrono::seconds(60)) {
    const std::string text = file_text(path);
    const std::size_t lines = count_lines(text);
    seen = lines > 0 ? lines - 1 : 0;
    if (seen >= wanted_rows) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ::kill(child, SIGKILL);
  int status = 0;
  REQUIRE(::waitpid(child, &status, 0) == child);
  CHECK(WIFSIGNALED(status));  // killed, not finished
  REQUIRE(seen >= wanted_rows);
  const auto contents = read_impact_csv_file<double>(path);
  CHECK(contents.has_header);
  const auto& rows = contents.records;
  CHECK(rows.size() >= seen);
  MESSAGE("rows seen before the kill: ", seen, ", parsed after it: ", rows.size(),
          ", torn last line dropped: ", contents.dropped_torn_line);
  for (const auto& r : rows) {
    CHECK(std::isfinite(r.time));
    CHECK(std::isfinite(r.impact_speed));
    CHECK(r.impact_speed == doctest::Approx(r.velocity.norm()).epsilon(1e-12).scale(0));
    CHECK(r.normal_speed > 0);
  }
  // The same scene uninterrupted, up to as many impacts: the same rows, exactly.
  auto reference = paper_scene(1000000, ImpactLog<double>{});
  StopConditions<double> stop;
  stop.target_impacts = rows.size();
  reference.run(stop);
  const auto& log = reference.observer<ImpactLog<double>>();
  REQUIRE(log.size() >= rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i)
    CHECK(row_text(rows[i]) == row_text(log.records()[i]));
  std::filesystem::remove(path);
}
