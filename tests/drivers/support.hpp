// Shared helpers of the drivers tests: a board configuration, reproducible input words, the
// emulator's path, and the result of LinkSession::stream() in one shape for success and failure.
#pragma once

#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "drivers/link_session.hpp"
#include "../common/paper_config.hpp"

extern "C" {
#include "c3x_float.h"
#include "wire.h"
}

namespace drivers_test {

// The paper's filter (phi = 1.023, -0.042; theta = -0.997) with R/Q = 10.
inline drivers::FilterConfig paper_config() { return drivers::filter_config(test_common::paper_configure(1e-7)); }

// Gyro-like samples (bias + white noise) as C3x words; reproducible from the seed.
inline std::vector<std::uint32_t> drift_words(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 8e-4);
  std::vector<std::uint32_t> w(n);
  for (auto& x : w) x = c3x_from_double(2.4899 + noise(rng));
  return w;
}

// stream() returns the LinkStats, or an Error carrying them (Error::link_stats): the tests read
// both the same way.
struct StreamOutcome {
  bool ok = false;
  std::optional<drivers::Error> error;
  std::size_t samples_done = 0;  // output words [0, samples_done) are valid
  std::vector<std::string> events;
  drivers::LinkStats stats;
};

inline StreamOutcome outcome_of(const drivers::Expected<drivers::LinkStats, drivers::Error>& r) {
  StreamOutcome o;
  o.ok = r.has_value();
  if (r) {
    o.stats = *r;
  } else {
    o.error = r.error();
    if (r.error().link_stats) o.stats = *r.error().link_stats;
  }
  o.samples_done = o.stats.samples_done;
  o.events = o.stats.events;
  return o;
}

inline std::string emulator_path() {
#ifdef VC33_EMU_PATH
  return VC33_EMU_PATH;
#else
  return {};
#endif
}

#define REQUIRE_EMULATOR()                                                  \
  do {                                                                      \
    if (drivers_test::emulator_path().empty())                              \
      GTEST_SKIP() << "vc33-emu target not available in this build";        \
  } while (0)

}  // namespace drivers_test
