// A markdown table that a test reads from a document, so the document and the test cannot
// disagree: the rows between `<!-- BEGIN NAME` and `<!-- END NAME -->` (docs/emulator.md's
// acceptance matrix and adversary table). Header-only; used by tests/acceptance and
// tests/adversary.
#pragma once

#include <cctype>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_support.hpp"

namespace rig::test {

// The cells of one `| a | b |` line, trimmed.
inline std::vector<std::string> table_cells(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  for (std::size_t i = 1; i < line.size(); ++i) {
    if (line[i] == '|') {
      const auto b = cell.find_first_not_of(' '), e = cell.find_last_not_of(' ');
      out.push_back(b == std::string::npos ? std::string() : cell.substr(b, e - b + 1));
      cell.clear();
    } else {
      cell += line[i];
    }
  }
  return out;
}

// A table row's name as a GoogleTest parameter name: every character but letters and digits
// becomes '_' ("IEEE-754 board" -> "IEEE_754_board", "ulp-late" -> "ulp_late").
inline std::string param_name(std::string c) {
  for (char& ch : c)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return c;
}

struct DocTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;  // each with header.size() cells
  std::vector<std::string> lines;              // each row's source line, for messages
};

// The table between `<!-- BEGIN marker` and `<!-- END marker -->` in `doc_path`: its header and its
// rows (the `|---|` rule skipped). Throws std::runtime_error naming the file for missing markers
// and the line for a row whose cell count is not the header's.
inline DocTable read_doc_table(const std::string& doc_path, const std::string& marker) {
  const std::string doc = slurp(doc_path);
  const auto begin = doc.find("<!-- BEGIN " + marker);
  const auto end = doc.find("<!-- END " + marker + " -->");
  if (begin == std::string::npos || end == std::string::npos) throw std::runtime_error(doc_path + ": no " + marker);
  DocTable t;
  std::size_t at = doc.find('\n', begin);  // past the marker line
  while (at != std::string::npos && at < end) {
    const std::size_t next = doc.find('\n', at + 1);
    const std::string line = doc.substr(at + 1, (next == std::string::npos ? doc.size() : next) - at - 1);
    at = next;
    if (line.rfind("|", 0) != 0) continue;
    auto c = table_cells(line);
    if (t.header.empty()) {
      t.header = std::move(c);
      continue;
    }
    if (!c.empty() && c[0].rfind("-", 0) == 0) continue;
    if (c.size() != t.header.size())
      throw std::runtime_error(doc_path + ": " + marker + " row with " + std::to_string(c.size()) + " cells: " + line);
    t.rows.push_back(std::move(c));
    t.lines.push_back(line);
  }
  return t;
}

}  // namespace rig::test
