// libFuzzer target: the drift-model file reader (rig/analysis/model_file.hpp parse_model) on
// arbitrary text. Bad input must end in rig::InputError; anything else escaping is a crash. A
// model that parses must write back (format_model) to text that parses to the same model.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "rig/analysis/model_file.hpp"
#include "rig/support/errors.hpp"

#define CHECK(cond) \
  do {              \
    if (!(cond)) std::abort(); \
  } while (0)

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  rig::analysis::DriftModel m;
  try {
    m = rig::analysis::parse_model(text, "fuzz.toml");
  } catch (const rig::InputError&) {
    return 0;
  }
  CHECK(m.ar.size() == static_cast<std::size_t>(m.p) && m.ma.size() == static_cast<std::size_t>(m.q));
  CHECK(m.rate_hz > 0.0);
  rig::analysis::DriftModel back;
  try {
    back = rig::analysis::parse_model(rig::analysis::format_model(m), "fuzz-written.toml");
  } catch (const rig::InputError&) {
    std::abort();  // what the rig writes it must read
  }
  CHECK(back.p == m.p && back.q == m.q && back.ar == m.ar && back.ma == m.ma);
  CHECK(back.sigma2 == m.sigma2 && back.rate_hz == m.rate_hz && back.bias == m.bias);
  CHECK(back.trend_per_s == m.trend_per_s && back.trend2_per_s2 == m.trend2_per_s2);
  CHECK(back.source_path == m.source_path && back.source_sha256 == m.source_sha256);
  return 0;
}
