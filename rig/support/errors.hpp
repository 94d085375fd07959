// Errors raised at the rig's boundaries (files, command line, scenario keys), and the exit codes
// every command shares. Documented for users in README.md ("Exit codes").
#pragma once

#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace rig {

// Exit codes of every `rig` command.
enum ExitCode : int {
  kExitOk = 0,           // success; for `rig run`: every acceptance criterion passed
  kExitAcceptance = 1,   // `rig run`: at least one acceptance criterion failed
  kExitError = 2,        // bad input or usage, link failure, I/O error
  kExitDamaged = 3,      // `rig report`: the run's stored data is damaged (a stream fails its CRC-32 or is
                         // missing); the report is written and says so on its first page
};

// Bad input: names the source (file or option), and where known the line and field.
class InputError : public std::runtime_error {
 public:
  InputError(std::string source, std::optional<std::size_t> line, std::string field, std::string reason)
      : std::runtime_error(format(source, line, field, reason)),
        source_(std::move(source)), line_(line), field_(std::move(field)), reason_(std::move(reason)) {}
  InputError(std::string source, std::string reason)
      : InputError(std::move(source), std::nullopt, std::string{}, std::move(reason)) {}

  const std::string& source() const noexcept { return source_; }
  std::optional<std::size_t> line() const noexcept { return line_; }
  const std::string& field() const noexcept { return field_; }
  const std::string& reason() const noexcept { return reason_; }

 private:
  static std::string format(const std::string& source, std::optional<std::size_t> line,
                            const std::string& field, const std::string& reason) {
    std::string where = source;
    if (line) where += fmt::format(":{}", *line);
    if (!field.empty()) where += fmt::format(": {}", field);
    return fmt::format("{}: {}", where, reason);
  }
  std::string source_;
  std::optional<std::size_t> line_;
  std::string field_;
  std::string reason_;
};

}  // namespace rig
