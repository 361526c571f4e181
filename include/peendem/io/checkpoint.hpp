// peendem/io/checkpoint.hpp: checkpoint files of a running scene, and the archives that write
// and read them.
//
// A checkpoint holds the scene's whole state between two steps: particles (both stores of
// multi-rate stepping), open contacts with their tangential springs, shots waiting to enter,
// the emitter (its random engine included), the spot counter, the counters and the energy
// ledger, and every observer. Resuming means building the same Simulation (same settings and
// policies) and loading the file into it; the resumed run then continues exactly as the
// uninterrupted one would: the same impacts, byte for byte, and the same energy ledger to the
// last bit (open contacts are written and read back in their order; tests/io/test_checkpoint.cpp).
//
// The format is binary, for the same build: a header (magic, format version, the scalar's
// size and a signature of the Simulation type), then each part in a fixed order. Files are
// written to a temporary name and renamed, so a crash leaves the previous checkpoint intact.
// A file from another scene composition, a truncated or corrupt file, is rejected with a
// peendem::invalid_argument naming "checkpoint".
//
// A type takes part by a member `template <class Archive> void checkpoint(Archive&)` that
// passes each member to the archive (`a(x)`, the same code for writing and reading: the
// archive knows its direction). Types that own nothing (trivially destructible, standard
// layout: scalars, Eigen fixed-size vectors, plain structs of them, the random engine) are
// copied as bytes; std::string, vectors and maps element by element.
#pragma once

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <istream>
#include <optional>
#include <ostream>
#include <string>
#include <type_traits>
#include <typeinfo>
#include <unordered_map>
#include <utility>
#include <vector>

#include "peendem/core/detail/read_file.hpp"
#include "peendem/core/error.hpp"

namespace peendem {

namespace detail {
template <class>
inline constexpr bool always_false = false;
/// Copied as bytes: owns nothing (no destructor to run) and has a plain layout. Raw pointers
/// would pass this test; no type peendem checkpoints holds one.
template <class X>
inline constexpr bool plain_bytes =
    std::is_trivially_copyable_v<X> ||
    (std::is_trivially_destructible_v<X> && std::is_standard_layout_v<X>);
inline constexpr char checkpoint_magic[16] = "peendem-ckpt\n\0";
inline constexpr std::uint32_t checkpoint_version = 1;
}  // namespace detail

/// Writes values to a binary stream.
class CheckpointWriter {
public:
  static constexpr bool reading = false;
  explicit CheckpointWriter(std::ostream& out) : out_(out) {}

  template <class X>
  void operator()(X& x) {
    if constexpr (requires { x.checkpoint(*this); }) {
      x.checkpoint(*this);
    } else if constexpr (detail::plain_bytes<X>) {
      out_.write(reinterpret_cast<const char*>(&x), sizeof(X));
    } else if constexpr (std::is_same_v<X, std::string>) {
      size(x.size());
      out_.write(x.data(), std::streamsize(x.size()));
    } else if constexpr (requires { x.size(); x.begin(); typename X::value_type; }) {
      size(x.size());  // vectors (and vector-like) element by element; maps as pairs
      for (auto& e : x) {
        if constexpr (requires { e.first; e.second; }) {
          auto key = e.first;
          (*this)(key);
          (*this)(e.second);
        } else {
          (*this)(e);
        }
      }
    } else {
      static_assert(detail::always_false<X>, "give this type a checkpoint(Archive&) member");
    }
    if (!out_) throw simulation_error("checkpoint: write failed");
  }

private:
  void size(std::size_t n) {
    std::uint64_t v = n;
    out_.write(reinterpret_cast<const char*>(&v), sizeof v);
  }
  std::ostream& out_;
};

/// Reads what CheckpointWriter wrote, in the same order.
class CheckpointReader {
public:
  static constexpr bool reading = true;
  explicit CheckpointReader(std::istream& in) : in_(in) {}

  template <class X>
  void operator()(X& x) {
    if constexpr (requires { x.checkpoint(*this); }) {
      x.checkpoint(*this);
    } else if constexpr (detail::plain_bytes<X>) {
      in_.read(reinterpret_cast<char*>(&x), sizeof(X));
    } else if constexpr (std::is_same_v<X, std::string>) {
      x.resize(size());
      in_.read(x.data(), std::streamsize(x.size()));
    } else if constexpr (requires { x.clear(); x.emplace(std::declval<typename X::key_type>(),
                                                          std::declval<typename X::mapped_type>()); }) {
      x.clear();
      for (std::size_t n = size(), k = 0; k < n; ++k) {
        typename X::key_type key{};
        typename X::mapped_type value{};
        (*this)(key);
        (*this)(value);
        x.emplace(std::move(key), std::move(value));
      }
    } else if constexpr (requires { x.resize(std::size_t(0)); x.begin(); typename X::value_type; }) {
      x.resize(size());
      for (auto& e : x) (*this)(e);
    } else {
      static_assert(detail::always_false<X>, "give this type a checkpoint(Archive&) member");
    }
    if (!in_) fail("truncated");
  }

  [[noreturn]] static void fail(const std::string& why) {
    throw invalid_argument("checkpoint", "checkpoint: " + why +
                                             "; expected a file this scene wrote");
  }

private:
  std::size_t size() {
    std::uint64_t v = 0;
    in_.read(reinterpret_cast<char*>(&v), sizeof v);
    if (!in_ || v > (std::uint64_t(1) << 40)) fail("truncated or corrupt length");
    return std::size_t(v);
  }
  std::istream& in_;
};

/// Writes the scene's state to `out` (header, then sim.checkpoint(writer)).
template <class Sim>
void save_checkpoint(Sim& sim, std::ostream& out) {
  CheckpointWriter a(out);
  char magic[16];
  std::memcpy(magic, detail::checkpoint_magic, sizeof magic);
  std::uint32_t version = detail::checkpoint_version, scalar = sizeof(typename Sim::scalar_type);
  std::string signature = typeid(Sim).name();
  a(magic);
  a(version);
  a(scalar);
  a(signature);
  sim.checkpoint(a);
}

/// Restores a state save_checkpoint wrote into `sim`, a scene built with the same settings and
/// policies. Throws peendem::invalid_argument naming "checkpoint" on a file of another scene
/// type, another format version, or a truncated file; `sim` is then unusable.
template <class Sim>
void load_checkpoint(Sim& sim, std::istream& in) {
  CheckpointReader a(in);
  char magic[16] = {};
  std::uint32_t version = 0, scalar = 0;
  std::string signature;
  a(magic);
  if (std::memcmp(magic, detail::checkpoint_magic, sizeof magic) != 0)
    CheckpointReader::fail("not a peendem checkpoint");
  a(version);
  if (version != detail::checkpoint_version)
    CheckpointReader::fail("format version " + std::to_string(version) + ", this build reads " +
                           std::to_string(detail::checkpoint_version));
  a(scalar);
  a(signature);
  if (scalar != sizeof(typename Sim::scalar_type) || signature != typeid(Sim).name())
    CheckpointReader::fail("written by another scene composition (" + signature + ")");
  sim.checkpoint(a);
}

/// save_checkpoint to `path`, through a temporary file renamed into place.
template <class Sim>
void save_checkpoint(Sim& sim, const std::filesystem::path& path) {
  std::filesystem::path tmp = path;
  tmp += ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw invalid_argument("checkpoint", "checkpoint: cannot write " + tmp.string());
    save_checkpoint(sim, out);
    out.flush();
    if (!out) throw simulation_error("checkpoint: write to " + tmp.string() + " failed");
  }
  std::filesystem::rename(tmp, path);
}

template <class Sim>
void load_checkpoint(Sim& sim, const std::filesystem::path& path) {
  std::string reason;
  std::optional<std::ifstream> in = detail::open_input_file(path, reason);
  if (!in) throw invalid_argument("checkpoint", "checkpoint: " + path.string() + ": " + reason);
  load_checkpoint(sim, *in);
}

}  // namespace peendem
