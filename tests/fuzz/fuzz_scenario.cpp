// libFuzzer target: the strict scenario loader (rig/core/scenario.hpp parse_scenario) on arbitrary
// text. Bad input must end in rig::InputError naming the file; anything else escaping is a crash.
// A scenario that loads keeps the loader's promises: a name, at least one criterion, limits in
// order for a two-sided one, link numbers within what the session can use, sample counts within
// the run cap. Paths resolve under a folder that does not exist, so no file is read.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "rig/core/scenario.hpp"
#include "rig/support/errors.hpp"
#include "rig/support/input_limits.hpp"

#define CHECK(cond) \
  do {              \
    if (!(cond)) std::abort(); \
  } while (0)

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto s = rig::core::parse_scenario(text, "/nonexistent-rig-fuzz/s.toml", "/nonexistent-rig-fuzz/shared");
    CHECK(!s.name.empty());
    CHECK(!s.acceptance.empty());
    for (const auto& c : s.acceptance) {
      CHECK(std::isfinite(c.lower) && std::isfinite(c.upper));
      if (c.comparator == rig::core::Comparator::within) CHECK(c.lower <= c.upper);
    }
    CHECK(s.link.batch >= 1 && s.link.batch <= 128);
    CHECK(s.link.window >= 1 && s.link.window <= 16);
    CHECK(s.link.timeout_ms >= 1 && s.link.timeout_ms <= 600000);
    CHECK(s.source.samples <= rig::kMaxRunSamples);
    CHECK(std::isfinite(s.source.rate_hz) && s.source.rate_hz >= 0.0);
  } catch (const rig::InputError& e) {
    CHECK(std::string(e.what()).rfind("/nonexistent-rig-fuzz/s.toml", 0) == 0);
  }
  return 0;
}
