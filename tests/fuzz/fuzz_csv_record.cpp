// libFuzzer target: the CSV record reader (rig/analysis/record_io.hpp parse_csv_record) on
// arbitrary bytes. Bad input must end in rig::InputError; anything else escaping (std::out_of_range
// from a stoul, a bad_alloc, a sanitizer report) is a crash. A record that parses must keep the
// reader's promises: at least min_samples finite values, a finite positive rate, a time column as
// long as the values and strictly increasing. The first byte picks the options.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "rig/analysis/record_io.hpp"
#include "rig/support/errors.hpp"

#define CHECK(cond) \
  do {              \
    if (!(cond)) std::abort(); \
  } while (0)

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const unsigned pick = data[0];
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  rig::analysis::ReadOptions o;
  o.min_samples = 2;
  if (pick & 1) o.rate_hz = 100.0;
  if (pick & 2) o.column = (pick & 4) ? "1" : "rate";
  if (pick & 8) o.max_dt_deviation = 0.01;
  try {
    const auto rec = rig::analysis::parse_csv_record(text, "fuzz.csv", o);
    CHECK(rec.values.size() >= o.min_samples);
    CHECK(std::isfinite(rec.rate_hz) && rec.rate_hz > 0.0);
    for (double v : rec.values) CHECK(std::isfinite(v));
    if (rec.time_s) {
      CHECK(rec.time_s->size() == rec.values.size());
      for (std::size_t i = 1; i < rec.time_s->size(); ++i) CHECK((*rec.time_s)[i] > (*rec.time_s)[i - 1]);
    }
  } catch (const rig::InputError&) {
  }
  return 0;
}
