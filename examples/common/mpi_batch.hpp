// examples/common/mpi_batch.hpp: a batch of independent runs spread over MPI ranks, results
// back on every rank in run order, so what rank 0 writes is the serial program's output
// whatever the rank count. Built with PEENDEM_EXAMPLES_MPI defined (CMake found MPI), it uses
// MPI; without, the same calls run the batch serially in this process.
//
// Schedule: static round-robin (run i on rank i mod size). Runs are computed whole on one rank
// from their own seed, so the schedule changes only who computes a result, never the result.
// A run's result is text (RunRecord::serialise: numbers that read back exactly), which keeps
// the exchange to bytes. A run that throws on any rank makes the batch throw on every rank
// (with the first failing run's message), so no rank waits forever in a collective.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <stdexcept>
#include <string>
#include <vector>

#ifdef PEENDEM_EXAMPLES_MPI
#include <mpi.h>
#endif

namespace peendem_examples {

/// MPI_Init / MPI_Finalize for main's lifetime (a no-op without MPI).
class MpiSession {
public:
  MpiSession(int& argc, char**& argv) {
#ifdef PEENDEM_EXAMPLES_MPI
    MPI_Init(&argc, &argv);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
#else
    (void)argc, (void)argv;
#endif
  }
  ~MpiSession() {
#ifdef PEENDEM_EXAMPLES_MPI
    MPI_Finalize();
#endif
  }
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;

  [[nodiscard]] int rank() const noexcept { return rank_; }
  [[nodiscard]] int size() const noexcept { return size_; }
  [[nodiscard]] bool root() const noexcept { return rank_ == 0; }
  [[nodiscard]] static constexpr bool with_mpi() noexcept {
#ifdef PEENDEM_EXAMPLES_MPI
    return true;
#else
    return false;
#endif
  }
private:
  int rank_ = 0, size_ = 1;
};

/// Runs run_one(i) for i in [0, count), run i on rank i mod size; returns every result, in
/// run order, on every rank.
template <class RunOne>
std::vector<std::string> run_batch(const MpiSession& session, std::size_t count, RunOne&& run_one) {
  const auto size = std::size_t(session.size()), rank = std::size_t(session.rank());
  // Mine, in order, then an error flag: "" (fine) or the message of my first failing run.
  std::vector<std::string> mine;
  std::string error;
  for (std::size_t i = rank; i < count && error.empty(); i += size) {
    try {
      mine.push_back(run_one(i));
    } catch (const std::exception& e) {
      error = "run " + std::to_string(i) + ": " + e.what();
    }
  }
#ifdef PEENDEM_EXAMPLES_MPI
  if (size > 1) {
    // Every rank's strings and error as one byte buffer of length-prefixed strings.
    std::string packed;
    const auto put = [&](const std::string& s) {
      const std::uint64_t n = s.size();
      packed.append(reinterpret_cast<const char*>(&n), sizeof n);
      packed += s;
    };
    put(error);
    for (const std::string& s : mine) put(s);
    int length = int(packed.size());
    std::vector<int> lengths(size), offsets(size, 0);
    MPI_Allgather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, MPI_COMM_WORLD);
    for (std::size_t r = 1; r < size; ++r) offsets[r] = offsets[r - 1] + lengths[r - 1];
    std::string all(std::size_t(offsets[size - 1] + lengths[size - 1]), '\0');
    MPI_Allgatherv(packed.data(), length, MPI_CHAR, all.data(), lengths.data(), offsets.data(),
                   MPI_CHAR, MPI_COMM_WORLD);
    std::vector<std::string> results(count);
    std::string first_error;
    for (std::size_t r = 0; r < size; ++r) {
      std::size_t at = std::size_t(offsets[r]);
      const std::size_t end = at + std::size_t(lengths[r]);
      const auto get = [&] {
        std::uint64_t n = 0;
        std::copy_n(all.data() + at, sizeof n, reinterpret_cast<char*>(&n));
        at += sizeof n;
        std::string s = all.substr(at, n);
        at += n;
        return s;
      };
      const std::string rank_error = get();
      if (!rank_error.empty() && first_error.empty()) first_error = rank_error;
      for (std::size_t i = r; at < end; i += size) results[i] = get();
    }
    if (!first_error.empty()) throw std::runtime_error(first_error);
    return results;
  }
#endif
  if (!error.empty()) throw std::runtime_error(error);
  return mine;
}

}  // namespace peendem_examples
