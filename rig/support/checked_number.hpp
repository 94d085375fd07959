// Numbers read from scenario files, flags and URLs, checked for the type they end up in: nothing
// wraps, truncates or overflows silently. Each function returns the value or throws
// rig::InputError naming the source (file or flag), the line when known, and the field.
#pragma once

#include <charconv>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>

#include <fmt/format.h>

#include "rig/support/errors.hpp"

namespace rig {

// Where a number came from, for the error: "scenario.toml", 12, "link.window" or "--rate", {}, "".
struct NumberSource {
  std::string source;
  std::optional<std::size_t> line;
  std::string field;
  [[noreturn]] void fail(const std::string& why) const { throw InputError(source, line, field, why); }
};

// An integer already read as a wider value (a TOML integer is int64) into T within [lo, hi].
template <std::integral T>
T checked_integer(std::int64_t value, const NumberSource& where, T lo = std::numeric_limits<T>::min(),
                  T hi = std::numeric_limits<T>::max()) {
  // Compare in the widest types: int64 for signed limits, and negatives never reach an unsigned T.
  const bool below = std::cmp_less(value, lo);
  const bool above = std::cmp_greater(value, hi);
  if (below || above) where.fail(fmt::format("must be {} to {}, got {}", lo, hi, value));
  return static_cast<T>(value);
}

// A decimal integer given as text (a flag, a URL part) into T within [lo, hi]: digits only, with a
// leading '-' for a signed T; no spaces, no '+', no hex, no suffix.
template <std::integral T>
T parse_integer(std::string_view text, const NumberSource& where, T lo = std::numeric_limits<T>::min(),
                T hi = std::numeric_limits<T>::max()) {
  const auto range = [&] { return fmt::format("an integer from {} to {}", lo, hi); };
  if (text.empty()) where.fail(fmt::format("expected {}, got nothing", range()));
  T value{};
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (ec == std::errc::result_out_of_range) where.fail(fmt::format("{} is out of range: expected {}", text, range()));
  if (ec != std::errc() || ptr != end) where.fail(fmt::format("\"{}\" is not {}", text, range()));
  if (value < lo || value > hi) where.fail(fmt::format("{} is out of range: expected {}", text, range()));
  return value;
}

// A finite double within [lo, hi] (a flag or a value already read): NaN and infinities refused.
inline double checked_finite(double value, const NumberSource& where,
                             double lo = -std::numeric_limits<double>::max(),
                             double hi = std::numeric_limits<double>::max()) {
  if (!std::isfinite(value)) where.fail(fmt::format("must be a finite number, got {}", value));
  if (value < lo || value > hi) where.fail(fmt::format("must be {} to {}, got {}", lo, hi, value));
  return value;
}

// A finite double > 0 (a rate, a duration).
inline double checked_positive(double value, const NumberSource& where,
                               double hi = std::numeric_limits<double>::max()) {
  if (!std::isfinite(value) || !(value > 0.0) || value > hi)
    where.fail(hi < std::numeric_limits<double>::max() ? fmt::format("must be > 0 and <= {}, got {}", hi, value)
                                                       : fmt::format("must be a finite number > 0, got {}", value));
  return value;
}

// A CSV column given as text: a header name, or a 0-based index that fits a size_t (the reader
// refuses an index beyond the file's columns with the column count).
inline void check_column_text(const std::string& column, const NumberSource& where) {
  if (column.empty()) where.fail("expected a column index or header name, got nothing");
  if (column.find_first_not_of("0123456789") != std::string::npos) return;  // a name
  std::uint64_t index = 0;
  const auto [ptr, ec] = std::from_chars(column.data(), column.data() + column.size(), index);
  if (ec != std::errc() || ptr != column.data() + column.size())
    where.fail(fmt::format("column index {} is out of range (a 0-based index below {})", column,
                           std::numeric_limits<std::uint32_t>::max()));
  if (index >= std::numeric_limits<std::uint32_t>::max())
    where.fail(fmt::format("column index {} is out of range (a 0-based index below {})", column,
                           std::numeric_limits<std::uint32_t>::max()));
}

}  // namespace rig
