// One logging facade over spdlog for the host side: named loggers ("link", ...) writing to one
// shared stderr sink at one global level. drivers/ uses it now; rig and the emulator can use it
// too (it depends on nothing but spdlog and drivers/errors.hpp).
//
// The level: set_level() (what `rig --log-level` calls), else RIG_LOG_LEVEL from the
// environment, else RIG_LINK_TRACE=1 (an alias for trace), else warn. What goes where:
//   trace  every frame on the link, both ways (including broken ones)
//   debug  retransmit timeouts, go-back-N rewinds, NAKs
//   info   run events (board reset, restart, numeric fault flags) as they happen
//   warn   things the user should know that are not errors (an unknown RIG_LOG_LEVEL)
// Errors are returned to the caller (Expected), not logged: the caller decides how to report.
//
// Threading: get() and the loggers may be used from any thread (the sink is mutex-protected);
// set_level() may be called at any time. set_sink() is for tests: call it while nothing logs.
#pragma once

#include <optional>
#include <string_view>

#include <spdlog/common.h>
#include <spdlog/logger.h>

#include "drivers/errors.hpp"
#include "drivers/expected.hpp"

namespace drivers::logging {

using Level = spdlog::level::level_enum;

// The names --log-level and RIG_LOG_LEVEL accept, most verbose first.
inline constexpr std::string_view kLevelNames = "trace, debug, info, warn, error, critical, off";

std::optional<Level> parse_level(std::string_view name) noexcept;
std::string_view level_name(Level level) noexcept;

// The level the environment asks for, from the variables' values (nullptr = unset):
// RIG_LOG_LEVEL if set and not empty (an unknown name is a usage Error naming it and the
// accepted names), else trace if RIG_LINK_TRACE is set to anything but "" or "0", else warn.
Expected<Level, Error> level_from_environment(const char* rig_log_level, const char* rig_link_trace);

// The logger called `name`, created on first use at the current level. The reference stays
// valid for the life of the process.
spdlog::logger& get(std::string_view name);

void set_level(Level level);
Level level() noexcept;

// Sends every logger's output to `sink` instead of stderr (tests capture traces this way).
void set_sink(spdlog::sink_ptr sink);

}  // namespace drivers::logging
