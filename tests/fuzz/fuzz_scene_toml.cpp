// libFuzzer target: the shot_peening scene loader (examples/common/scene_options.hpp) fed
// arbitrary bytes as the scene file. It does what SceneFlags::resolve() does with a file (the
// embedded default scene, then the file's table, then the range checks) and then builds the
// scene and takes two steps of it. Expected outcomes are a usable scene or a rejection:
// toml::parse_error, peendem::invalid_argument naming its parameter, or config_error (the
// loader's own "unknown key", "expected a number", "not one of" messages). Anything else (a
// crash, another exception, a sanitizer or leak report) fails.
//
// Known upstream bug: toml++ up to 3.4.0 (Debian bookworm ships 3.3.0) reaches
// __builtin_unreachable() in is_non_ascii_horizontal_whitespace() for some non-ASCII code
// points where it looks for whitespace, e.g. the bare key `vélocité = 1` or the bytes cc aa
// (marzer/tomlplusplus issues 190 and 295, fixed on its master by pull request 305); this
// fuzzer found it within seconds. Until a fixed toml++ is packaged, inputs with a byte >= 0x80
// are skipped; build with -DPEENDEM_FUZZ_TOML_NON_ASCII=1 to fuzz them (the corpus file
// known_tomlplusplus_190_bare_unicode_key.toml then reproduces the bug at once).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#ifndef PEENDEM_FUZZ_TOML_NON_ASCII
#define PEENDEM_FUZZ_TOML_NON_ASCII 0
#endif

#include "scene_options.hpp"

namespace {

const peendem_examples::Config& default_config() {
  static const peendem_examples::Config config = [] {
    peendem_examples::Config c;
    peendem_examples::apply_toml(
        toml::parse(std::string_view(peendem_examples::default_scene),
                    std::string_view("default scene")), c,
        "default scene");
    return c;
  }();
  return config;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace peendem_examples;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
#if !PEENDEM_FUZZ_TOML_NON_ASCII
  for (const char ch : text)
    if (static_cast<unsigned char>(ch) >= 0x80) return -1;  // -1: not added to the corpus
#endif
  try {
    Config c = default_config();
    apply_toml(toml::parse(text, std::string_view("fuzz.toml")), c, "fuzz.toml");
    validate(c);
    const Scene scene = build_scene(c);
    with_scene_policies(c, scene, [&](auto restitution, auto pairs) {
      // Two steps of at most 8 fine steps each: a valid multi_rate up to 100000 would make
      // one step a run of minutes under the sanitizers (a libFuzzer timeout, not a finding).
      auto settings = scene.settings;
      settings.multi_rate.substeps = std::min(settings.multi_rate.substeps, 8);
      peendem::Simulation sim(settings, peendem::HertzMindlinExact{}, restitution, pairs,
                              peendem::CircularNozzle<double>(scene.nozzle));
      peendem::StopConditions<double> stop;
      stop.steps = 2;
      sim.run(stop);
      return 0;
    });
  } catch (const toml::parse_error&) {
  } catch (const config_error&) {
  } catch (const peendem::invalid_argument& e) {
    if (e.parameter().empty()) __builtin_trap();  // every rejection names what was wrong
  }
  return 0;
}
