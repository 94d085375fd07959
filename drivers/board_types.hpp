// The board link's vocabulary for the host (docs/protocol.md): filter forms, float formats and
// board states as C++ enums with their names, the configuration the host sends (FilterConfig),
// what the board says about itself (BoardInfo, BoardStatus) and the protocol's limits. All of it
// is generated from the tables of dsp-bridge/wire/wire.h, so every value, name and field is
// defined once, there; rig uses these types and never the wire's C names.
//
// Pure: no I/O, no state.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>

extern "C" {
#include "wire.h"
}

namespace drivers {

inline constexpr unsigned kProtocolVersion = WIRE_PROTOCOL_VERSION;
inline constexpr unsigned kMaxBatchSamples = WIRE_MAX_SAMPLES;  // samples per SAMPLES / FILTERED frame
inline constexpr unsigned kReplyCacheDepth = WIRE_REPLY_CACHE;  // FILTERED the board keeps: the window's limit

#define DRIVERS_ENUMERATOR_(NAME, cxx, code, text) cxx = code,
// CONFIGURE's form: paper, arma, steady.
enum class FilterForm : unsigned { WIRE_FORMS(DRIVERS_ENUMERATOR_) };
// HELLO's float_format: c3x, ieee32, float64 (named "double").
enum class FloatFormat : unsigned { WIRE_FLOAT_FORMATS(DRIVERS_ENUMERATOR_) };
// STATUS's state: unconfigured, ready, fault.
enum class BoardState : unsigned { WIRE_BOARD_STATES(DRIVERS_ENUMERATOR_) };
#undef DRIVERS_ENUMERATOR_

// The table's name ("paper", "c3x", "READY"); "unknown" for a value outside it (a board may send
// any byte).
std::string_view name(FilterForm form) noexcept;
std::string_view name(FloatFormat format) noexcept;
std::string_view name(BoardState state) noexcept;
// The name, or "unknown(N)" with the number for a value outside the table.
std::string to_string(FloatFormat format);

// Every value of the table, in order (for "expected one of ..." and parsers).
std::span<const FilterForm> filter_forms() noexcept;
std::span<const FloatFormat> float_formats() noexcept;
std::optional<FilterForm> filter_form_from_name(std::string_view name) noexcept;
std::optional<FloatFormat> float_format_from_name(std::string_view name) noexcept;
// "paper", "arma" or "steady" (for messages).
std::string filter_form_names();

namespace detail {
// The C++ type of each field kind of wire.h's tables.
using WireField_U8 = unsigned;
using WireField_U16 = unsigned;
using WireField_U32 = std::uint32_t;
using WireField_WORD = std::uint32_t;  // a C3x single-precision word
using WireField_TYPE = unsigned;
using WireField_FLOAT = FloatFormat;
using WireField_FORM = FilterForm;
using WireField_NAK = unsigned;
using WireField_ERR = unsigned;
using WireField_STATE = BoardState;
template <class T>
using Plain = std::remove_cvref_t<T>;
}  // namespace detail

#define DRIVERS_FIELD_(name, kind) detail::WireField_##kind name{};
#define DRIVERS_ARRAY_(name, kind, n) std::array<detail::WireField_##kind, n> name{};
// CONFIGURE (docs/protocol.md 5.2): form, p, q, phi_word[4], theta_word[3], q_word, r_word,
// p0_word, gain_word[4], bias_word, trend1_word, trend2_word, dt_word; coefficients as C3x words.
struct FilterConfig {
  WIRE_CONFIGURE_FIELDS(DRIVERS_FIELD_, DRIVERS_ARRAY_)
};
// HELLO (5.1): board_id, fw_version, proto_version, float_format, max_batch, max_state,
// boot_count, cpu_hz.
struct BoardInfo {
  WIRE_HELLO_FIELDS(DRIVERS_FIELD_, DRIVERS_ARRAY_)
};
// STATUS (5.9): state, next_index, frames_ok, crc_errors, framing_errors, fault_flags, boot_count.
struct BoardStatus {
  WIRE_STATUS_FIELDS(DRIVERS_FIELD_, DRIVERS_ARRAY_)
};
#undef DRIVERS_FIELD_
#undef DRIVERS_ARRAY_

#define DRIVERS_COPY_F_(name, kind) to.name = static_cast<detail::Plain<decltype(to.name)>>(from.name);
#define DRIVERS_COPY_A_(name, kind, n) \
  for (std::size_t i = 0; i < (n); ++i) to.name[i] = static_cast<detail::Plain<decltype(to.name[i])>>(from.name[i]);
// The fields of a message's table copied by name between two structs that have them (the C
// struct, the C++ one above, the filter core's kf_config), each converted to its target's type.
template <class To, class From>
To copy_configure_fields(const From& from) {
  To to{};
  WIRE_CONFIGURE_FIELDS(DRIVERS_COPY_F_, DRIVERS_COPY_A_)
  return to;
}
template <class To, class From>
To copy_hello_fields(const From& from) {
  To to{};
  WIRE_HELLO_FIELDS(DRIVERS_COPY_F_, DRIVERS_COPY_A_)
  return to;
}
template <class To, class From>
To copy_status_fields(const From& from) {
  To to{};
  WIRE_STATUS_FIELDS(DRIVERS_COPY_F_, DRIVERS_COPY_A_)
  return to;
}
#undef DRIVERS_COPY_F_
#undef DRIVERS_COPY_A_

// The configuration to send, from the filter core's kf_config (dsp-bridge/filter/kf_core.h; the
// same fields by name) or any struct with CONFIGURE's fields.
template <class Config>
FilterConfig filter_config(const Config& config) {
  return copy_configure_fields<FilterConfig>(config);
}

}  // namespace drivers
