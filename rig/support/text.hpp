// Text at the rig's boundaries: every string that reaches the results database, JSON, JUnit or a
// report is valid UTF-8, and an error quotes at most a short, escaped excerpt of a file's content.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace rig {

// Offset of the first byte that does not belong to a well-formed UTF-8 sequence (RFC 3629: no
// overlong forms, no surrogates, nothing above U+10FFFF), or npos when the whole text is valid.
std::size_t first_invalid_utf8(std::string_view text) noexcept;
inline bool is_valid_utf8(std::string_view text) noexcept { return first_invalid_utf8(text) == std::string_view::npos; }

// Throws InputError(source, field) when `text` is not valid UTF-8, naming the byte offset and value.
void require_utf8(std::string_view text, const std::string& source, const std::string& field);

// Valid UTF-8 for display: valid text unchanged, each byte of an invalid sequence as U+FFFD.
// For reading databases written before the boundary checks (docs/database.md).
std::string utf8_replacing_invalid(std::string_view text);

// Valid UTF-8 that keeps every byte recoverable: valid printable text unchanged; control
// characters other than tab and newline, DEL and every byte of an invalid sequence as \xNN.
std::string escape_bytes(std::string_view text);

// A short quotable excerpt of file content for an error message: at most `max_chars` characters
// (default kExcerptChars) of escape_bytes(text) on one line (newlines escaped too), in single
// quotes, with "..." and the full byte count when cut: 'root:x:0:0:root:/r...' (31 bytes).
inline constexpr std::size_t kExcerptChars = 24;
std::string excerpt(std::string_view text, std::size_t max_chars = kExcerptChars);

// XML (and HTML) text or attribute value: & < > " ' as entities (' as &#39;, which HTML 4 knows
// too), control characters XML 1.0 forbids as spaces, every byte of an invalid UTF-8 sequence as
// U+FFFD, so the document parses whatever a name or message holds. Where `newline_as_entity`, a
// newline becomes &#10; (a parser folds a raw newline in an attribute to a space); tab is kept.
std::string xml_escape(std::string_view text, bool newline_as_entity = false);

}  // namespace rig

namespace rig {

// Makes every string (values and object keys) of a JSON document valid UTF-8 in place, an invalid
// byte becoming U+FFFD, so dump() cannot throw type_error.316 on text read from an old database
// or a file. A template so rig/support needs no JSON library; use it with nlohmann::json.
template <class Json>
void make_strings_valid_utf8(Json& j) {
  if (j.is_string()) {
    auto& s = j.template get_ref<typename Json::string_t&>();
    if (!is_valid_utf8(s)) s = utf8_replacing_invalid(s);
  } else if (j.is_array()) {
    for (auto& e : j) make_strings_valid_utf8(e);
  } else if (j.is_object()) {
    bool keys_valid = true;
    for (auto it = j.begin(); it != j.end(); ++it) {
      keys_valid = keys_valid && is_valid_utf8(it.key());
      make_strings_valid_utf8(it.value());
    }
    if (!keys_valid) {
      Json fixed = Json::object();
      for (auto it = j.begin(); it != j.end(); ++it) fixed[utf8_replacing_invalid(it.key())] = std::move(it.value());
      j = std::move(fixed);
    }
  }
}

}  // namespace rig
