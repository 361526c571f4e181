// peendem/core/threads.hpp: optional OpenMP threads for the passes of a large scene.
//
// A build that compiles with OpenMP (CMake: link OpenMP::OpenMP_CXX; g++ -fopenmp) lets a scene
// split its per-pair and per-shot passes over threads (SceneSettings::threads). Each pass is
// written as a body over an index range [begin, end) that writes only what belongs to its own
// indices; a single thread calls it once over [0, n), several call it over contiguous chunks.
// Every index then goes through the same arithmetic, whatever the chunking, and every sum over
// indices is taken afterwards by one thread in index order, so the results are bit-identical
// to the serial run. Without OpenMP, threads > 1 is refused (see require_threads).
//
// Bit-identical also needs one compiled copy of each body: g++ may contract a * b + c into a
// fused multiply-add in one inlined copy and not in another (its FMA-chain heuristics look at
// the surrounding code). The scene's bodies are therefore member functions marked
// PEENDEM_NOINLINE, which the single thread and the team both call.
#pragma once

#include <algorithm>
#include <cstddef>
#include <string>
#include <string_view>

#include "peendem/core/error.hpp"

#if defined(__GNUC__) || defined(__clang__)
#define PEENDEM_NOINLINE __attribute__((noinline))
#else
#define PEENDEM_NOINLINE
#endif

namespace peendem {

/// Whether this translation unit was compiled with OpenMP (every translation unit of a program
/// that includes peendem should be compiled alike, as for NDEBUG).
inline constexpr bool openmp_enabled =
#if defined(_OPENMP)
    true;
#else
    false;
#endif

/// Checks a thread count (`parameter` names it in the message): 1 .. 1024, and 1 without
/// OpenMP.
inline void require_threads(std::string_view parameter, int threads) {
  require_in(parameter, threads, 1, bound::closed, 1024, bound::closed);
  if (threads > 1 && !openmp_enabled)
    throw invalid_argument(parameter,
                           std::string(parameter) + " = " + std::to_string(threads) +
                               " needs a build with OpenMP (link OpenMP::OpenMP_CXX, or "
                               "-fopenmp); this build allows only 1");
}

/// How many chunks for_chunks splits [0, n) into: up to `threads`, each of at least
/// min_per_thread indices; 1 without OpenMP.
[[nodiscard]] inline std::size_t chunk_count(int threads, std::size_t n,
                                             std::size_t min_per_thread) noexcept {
  if (!openmp_enabled || threads <= 1) return 1;
  const std::size_t most = n / std::max<std::size_t>(min_per_thread, 1);
  return std::max<std::size_t>(1, std::min<std::size_t>(std::size_t(threads), most));
}

/// Calls body(chunk, begin, end) for the chunk_count(threads, n, min_per_thread) contiguous
/// chunks of [0, n) (chunk 0 .. count - 1, in index order), in parallel when there are several;
/// one chunk is [0, n), called on this thread. The body must not throw (an exception cannot
/// leave an OpenMP region) and must write only what belongs to its own indices or chunk.
template <class Body>
void for_numbered_chunks(int threads, std::size_t n, std::size_t min_per_thread, Body&& body) {
  const std::size_t chunks = chunk_count(threads, n, min_per_thread);
  if (chunks == 1) {
    body(std::size_t(0), std::size_t(0), n);
    return;
  }
#if defined(_OPENMP)
#pragma omp parallel for schedule(static, 1) num_threads(int(chunks))
  for (std::size_t c = 0; c < chunks; ++c) body(c, n * c / chunks, n * (c + 1) / chunks);
#endif
}

/// for_numbered_chunks without the chunk's number: body(begin, end).
template <class Body>
void for_chunks(int threads, std::size_t n, std::size_t min_per_thread, Body&& body) {
  for_numbered_chunks(threads, n, min_per_thread,
                      [&](std::size_t, std::size_t begin, std::size_t end) { body(begin, end); });
}

}  // namespace peendem
