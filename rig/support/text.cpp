#include "rig/support/text.hpp"

#include <fmt/format.h>

#include "rig/support/errors.hpp"

namespace rig {
namespace {

// Length of the well-formed UTF-8 sequence starting at text[i], or 0 when there is none
// (RFC 3629 table 3-7 of the Unicode standard: the allowed second bytes depend on the first).
std::size_t sequence_length(std::string_view text, std::size_t i) noexcept {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char c = b(i);
  if (c < 0x80) return 1;
  std::size_t n = 0;
  unsigned char lo = 0x80, hi = 0xBF;
  if (c >= 0xC2 && c <= 0xDF) n = 2;
  else if (c == 0xE0) n = 3, lo = 0xA0;
  else if (c >= 0xE1 && c <= 0xEC) n = 3;
  else if (c == 0xED) n = 3, hi = 0x9F;  // no UTF-16 surrogates
  else if (c >= 0xEE && c <= 0xEF) n = 3;
  else if (c == 0xF0) n = 4, lo = 0x90;
  else if (c >= 0xF1 && c <= 0xF3) n = 4;
  else if (c == 0xF4) n = 4, hi = 0x8F;  // nothing above U+10FFFF
  else return 0;
  if (i + n > text.size()) return 0;
  if (b(i + 1) < lo || b(i + 1) > hi) return 0;
  for (std::size_t k = 2; k < n; ++k)
    if (b(i + k) < 0x80 || b(i + k) > 0xBF) return 0;
  return n;
}

std::string hex_byte(unsigned char c) { return fmt::format("\\x{:02X}", c); }

}  // namespace

std::string xml_escape(std::string_view text, bool newline_as_entity) {
  std::string r;
  r.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    const char c = text[i];
    const std::size_t n = sequence_length(text, i);
    if (n == 0) {
      r += "\xEF\xBF\xBD";
      ++i;
      continue;
    }
    if (n > 1) {
      r.append(text, i, n);
      i += n;
      continue;
    }
    switch (c) {
      case '&': r += "&amp;"; break;
      case '<': r += "&lt;"; break;
      case '>': r += "&gt;"; break;
      case '"': r += "&quot;"; break;
      case '\'': r += "&#39;"; break;
      case '\n': r += newline_as_entity ? "&#10;" : "\n"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t') r += ' ';
        else r += c;
    }
    ++i;
  }
  return r;
}

std::size_t first_invalid_utf8(std::string_view text) noexcept {
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t n = sequence_length(text, i);
    if (n == 0) return i;
    i += n;
  }
  return std::string_view::npos;
}

void require_utf8(std::string_view text, const std::string& source, const std::string& field) {
  const std::size_t at = first_invalid_utf8(text);
  if (at == std::string_view::npos) return;
  throw InputError(source, std::nullopt, field,
                   fmt::format("not valid UTF-8: byte 0x{:02X} at offset {} in {}", static_cast<unsigned char>(text[at]),
                               at, excerpt(text)));
}

std::string utf8_replacing_invalid(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t n = sequence_length(text, i);
    if (n == 0) {
      out += "\xEF\xBF\xBD";  // U+FFFD REPLACEMENT CHARACTER
      ++i;
    } else {
      out.append(text.substr(i, n));
      i += n;
    }
  }
  return out;
}

namespace {
// Calls emit(token) for each displayable token of `text`: a valid character, or an escape.
template <class Emit>
void escaped_tokens(std::string_view text, bool escape_line_breaks, Emit&& emit) {
  for (std::size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    const std::size_t n = sequence_length(text, i);
    if (n == 0) {
      if (!emit(hex_byte(c))) return;
      ++i;
      continue;
    }
    const bool control = n == 1 && (c < 0x20 || c == 0x7F);
    const bool kept_break = !escape_line_breaks && (c == '\n' || c == '\t');
    if (control && !kept_break) {
      if (!emit(c == '\n' ? std::string("\\n") : c == '\t' ? std::string("\\t") : c == '\r' ? std::string("\\r")
                                                                                            : hex_byte(c)))
        return;
    } else if (!emit(std::string(text.substr(i, n)))) {
      return;
    }
    i += n;
  }
}
}  // namespace

std::string escape_bytes(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  escaped_tokens(text, false, [&](const std::string& t) {
    out += t;
    return true;
  });
  return out;
}

std::string excerpt(std::string_view text, std::size_t max_chars) {
  std::string out;
  std::size_t chars = 0;
  bool cut = false;
  escaped_tokens(text, true, [&](const std::string& t) {
    const std::size_t width = (static_cast<unsigned char>(t[0]) & 0x80) ? 1 : t.size();
    if (chars + width > max_chars) {
      cut = true;
      return false;
    }
    out += t;
    chars += width;
    return true;
  });
  if (!cut) return "'" + out + "'";
  return fmt::format("'{}...' ({} bytes)", out, text.size());
}

}  // namespace rig
