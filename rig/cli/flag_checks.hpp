// Validators for numeric flags, run on the text before CLI11 converts it: CLI11 2.1 turns "-1"
// into 18446744073709551615 for an unsigned option, saturates "99999999999999999999", and reads
// "0x10" as 16. These accept decimal digits only (a '-' for a signed type), within the range of
// the option's real type and its meaning, and finite numbers for floating options.
#pragma once

#include <charconv>
#include <cmath>
#include <limits>
#include <string>
#include <system_error>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "rig/support/checked_number.hpp"

namespace rig::cli {

// An integer flag of type T within [lo, hi].
template <std::integral T>
CLI::Validator integer_in(T lo = std::numeric_limits<T>::min(), T hi = std::numeric_limits<T>::max()) {
  return CLI::Validator(
      [lo, hi](std::string& text) -> std::string {
        try {
          (void)rig::parse_integer<T>(text, {"", {}, ""}, lo, hi);
        } catch (const rig::InputError& e) {
          return e.reason();
        }
        return {};
      },
      fmt::format("INT in [{}, {}]", lo, hi));
}

// A finite floating-point flag within [lo, hi] (open at `lo` when lo_open: a rate, a level).
inline CLI::Validator finite_in(double lo = -std::numeric_limits<double>::max(),
                                double hi = std::numeric_limits<double>::max(), bool lo_open = false) {
  return CLI::Validator(
      [lo, hi, lo_open](std::string& text) -> std::string {
        double v = 0.0;
        const char* end = text.data() + text.size();
        const auto [ptr, ec] = std::from_chars(text.data(), end, v);
        if (text.empty() || ptr != end || (ec != std::errc() && ec != std::errc::result_out_of_range))
          return fmt::format("\"{}\" is not a number", text);
        if (ec == std::errc::result_out_of_range || !std::isfinite(v))
          return fmt::format("{} is not a finite number", text);
        if ((lo_open ? !(v > lo) : v < lo) || v > hi)
          return fmt::format("{} is out of range: expected {} {} to {}", text, lo_open ? "more than" : "from", lo, hi);
        return {};
      },
      fmt::format("NUMBER in {}{}, {}]", lo_open ? "(" : "[", lo, hi));
}

inline CLI::Validator positive_finite() { return finite_in(0.0, std::numeric_limits<double>::max(), true); }
inline CLI::Validator probability() { return finite_in(0.0, 1.0); }
inline CLI::Validator open_unit_interval() {  // a significance level or confidence: (0, 1)
  return finite_in(0.0, std::nextafter(1.0, 0.0), true);
}

}  // namespace rig::cli
