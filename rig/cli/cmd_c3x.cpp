// `rig c3x encode|decode`: convert between decimal values and TMS320C3x floating-point words
// (single precision, or 40-bit extended with --extended). Format details: docs/c3x-float.md.
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "c3x_float.h"
#include "rig/cli/command.hpp"
#include "rig/support/errors.hpp"

// Named per command so the commands compile as one unity source (rig/cli/CMakeLists.txt).
namespace rig_cmd_c3x {
namespace {

constexpr const char* kOutOfRange =
    "out of the C3x range (most positive 3.40282347e+38, most negative -3.40282367e+38); refused, not saturated";
constexpr const char* kTooSmall =
    "nonzero but below the smallest C3x magnitude (2^-127 = 5.87747175e-39); refused, not flushed to 0";

struct Opts {
  bool extended = false;
};

// Values and words are taken from the raw argument list (allow_extras), so negative numbers
// such as -1.5 need no "--" separator.
std::vector<std::string> arguments(CLI::App& sub, const char* what) {
  std::vector<std::string> args = sub.remaining();
  if (args.empty()) throw rig::InputError("c3x " + std::string(what), "at least one argument is required");
  return args;
}

double parse_value(const std::string& text) {
  const std::string source = "c3x encode";
  if (text.empty()) throw rig::InputError(source, std::nullopt, "''", "empty value");
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0')
    throw rig::InputError(source, std::nullopt, "'" + text + "'", "not a decimal number");
  if (errno == ERANGE && std::fabs(v) > 1.0)
    throw rig::InputError(source, std::nullopt, "'" + text + "'", kOutOfRange);
  if (errno == ERANGE) throw rig::InputError(source, std::nullopt, "'" + text + "'", kTooSmall);
  if (std::isnan(v) || std::isinf(v))
    throw rig::InputError(source, std::nullopt, "'" + text + "'",
                          "NaN and infinities have no C3x encoding (refused, not saturated)");
  return v;
}

// Parses a hexadecimal word of at most max_digits digits (optional 0x prefix).
std::uint64_t parse_word(const std::string& text, int max_digits) {
  const std::string source = "c3x decode";
  std::string digits = text;
  if (digits.size() >= 2 && digits[0] == '0' && (digits[1] == 'x' || digits[1] == 'X')) digits = digits.substr(2);
  if (digits.empty())
    throw rig::InputError(source, std::nullopt, "'" + text + "'", "not a hexadecimal word");
  for (char c : digits)
    if (!std::isxdigit(static_cast<unsigned char>(c)))
      throw rig::InputError(source, std::nullopt, "'" + text + "'", "not a hexadecimal word");
  if (static_cast<int>(digits.size()) > max_digits)
    throw rig::InputError(source, std::nullopt, "'" + text + "'",
                          fmt::format("too many hex digits (at most {})", max_digits));
  return std::strtoull(digits.c_str(), nullptr, 16);
}

int run_encode(CLI::App& sub, const Opts& o) {
  std::vector<std::string> lines;
  for (const std::string& text : arguments(sub, "encode")) {
    const double v = parse_value(text);
    unsigned flags = 0;
    std::string line;
    if (o.extended) {
      const c3x_ext x = c3x_ext_from_double_flags(v, &flags);
      const std::uint64_t word40 = (static_cast<std::uint64_t>(static_cast<std::uint32_t>(x.exp) & 0xFFu) << 32) | x.mant;
      line = fmt::format("0x{:010X}", word40);
    } else {
      line = fmt::format("0x{:08X}", static_cast<std::uint32_t>(c3x_from_double_flags(v, &flags)));
    }
    if (flags & C3X_FLAG_V) throw rig::InputError("c3x encode", std::nullopt, "'" + text + "'", kOutOfRange);
    if (flags & C3X_FLAG_UF) throw rig::InputError("c3x encode", std::nullopt, "'" + text + "'", kTooSmall);
    lines.push_back(line);
  }
  for (const auto& l : lines) fmt::print("{}\n", l);
  return rig::kExitOk;
}

int run_decode(CLI::App& sub, const Opts& o) {
  std::vector<std::string> lines;
  for (const std::string& text : arguments(sub, "decode")) {
    if (o.extended) {
      const std::uint64_t w = parse_word(text, 10);
      c3x_ext x;
      const unsigned byte = static_cast<unsigned>(w >> 32) & 0xFFu;
      x.exp = static_cast<dsp_i32>(byte) - ((byte & 0x80u) ? 256 : 0);
      x.mant = static_cast<dsp_u32>(w & 0xFFFFFFFFu);
      lines.push_back(fmt::format("{:.11g}", c3x_ext_to_double(x)));
    } else {
      const std::uint64_t w = parse_word(text, 8);
      lines.push_back(fmt::format("{:.9g}", c3x_to_double(static_cast<dsp_u32>(w))));
    }
  }
  for (const auto& l : lines) fmt::print("{}\n", l);
  return rig::kExitOk;
}

const bool registered = rig::cli::register_command(
    {60, "c3x", "Convert values to and from TMS320C3x floating-point words", [](CLI::App& sub) -> rig::cli::Runner {
       sub.require_subcommand(1);
       auto o = std::make_shared<Opts>();
       CLI::App* enc = sub.add_subcommand("encode", "Print the nearest C3x word (0x%08X) of each decimal VALUE");
       enc->add_flag("--extended", o->extended, "40-bit extended words (0x%010X: exponent byte, then 32-bit mantissa)");
       enc->allow_extras();
       enc->footer("Exit 2 for non-numbers, NaN/inf and values outside the C3x range (refused, never saturated).");
       CLI::App* dec = sub.add_subcommand("decode", "Print the value (%.9g) of each hexadecimal C3x WORD");
       dec->add_flag("--extended", o->extended, "40-bit extended words (up to 10 hex digits), printed with %.11g");
       dec->allow_extras();
       return [o, enc, dec] {
         if (enc->parsed()) return run_encode(*enc, *o);
         return run_decode(*dec, *o);
       };
     }});

}  // namespace
}  // namespace rig_cmd_c3x
