#include "drivers/board_types.hpp"

#include <algorithm>

#include <fmt/format.h>

namespace drivers {
namespace {

#define DRIVERS_VALUE_(NAME, cxx, code, text) FilterForm::cxx,
constexpr FilterForm kForms[] = {WIRE_FORMS(DRIVERS_VALUE_)};
#undef DRIVERS_VALUE_
#define DRIVERS_VALUE_(NAME, cxx, code, text) FloatFormat::cxx,
constexpr FloatFormat kFloatFormats[] = {WIRE_FLOAT_FORMATS(DRIVERS_VALUE_)};
#undef DRIVERS_VALUE_

template <class E, std::size_t N>
std::optional<E> by_name(const E (&values)[N], std::string_view wanted) noexcept {
  for (const E v : values)
    if (name(v) == wanted) return v;
  return std::nullopt;
}

}  // namespace

std::string_view name(FilterForm form) noexcept { return wire_form_name(static_cast<unsigned>(form)); }
std::string_view name(FloatFormat format) noexcept { return wire_float_format_name(static_cast<unsigned>(format)); }
std::string_view name(BoardState state) noexcept { return wire_state_name(static_cast<unsigned>(state)); }

std::string to_string(FloatFormat format) {
  if (std::find(std::begin(kFloatFormats), std::end(kFloatFormats), format) != std::end(kFloatFormats))
    return std::string(name(format));
  return fmt::format("unknown({})", static_cast<unsigned>(format));
}

std::span<const FilterForm> filter_forms() noexcept { return kForms; }
std::span<const FloatFormat> float_formats() noexcept { return kFloatFormats; }
std::optional<FilterForm> filter_form_from_name(std::string_view n) noexcept { return by_name(kForms, n); }
std::optional<FloatFormat> float_format_from_name(std::string_view n) noexcept { return by_name(kFloatFormats, n); }

std::string filter_form_names() {
  std::string out;
  for (std::size_t i = 0; i < std::size(kForms); ++i) {
    if (i > 0) out += i + 1 == std::size(kForms) ? " or " : ", ";
    out += fmt::format("\"{}\"", name(kForms[i]));
  }
  return out;
}

}  // namespace drivers
