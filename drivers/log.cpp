#include "drivers/log.hpp"

#include <array>
#include <atomic>
#include <cstdlib>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include <fmt/format.h>
#include <spdlog/sinks/stdout_sinks.h>

namespace drivers::logging {
namespace {

constexpr std::array<std::pair<std::string_view, Level>, 7> kLevels{{
    {"trace", Level::trace},
    {"debug", Level::debug},
    {"info", Level::info},
    {"warn", Level::warn},
    {"error", Level::err},
    {"critical", Level::critical},
    {"off", Level::off},
}};

class Registry {
 public:
  Registry() {
    auto from_env = level_from_environment(std::getenv("RIG_LOG_LEVEL"), std::getenv("RIG_LINK_TRACE"));
    level_ = from_env ? *from_env : Level::warn;
    if (!from_env) get("log").warn("{}; using warn", from_env.error().message);
  }

  spdlog::logger& get(std::string_view name) {
    std::lock_guard lk(m_);
    auto it = loggers_.find(name);
    if (it == loggers_.end()) {
      auto logger = std::make_shared<spdlog::logger>(std::string(name), sink_);
      logger->set_pattern("[%H:%M:%S.%e] [%n] [%l] %v");
      logger->set_level(level_.load());
      it = loggers_.emplace(std::string(name), std::move(logger)).first;
    }
    return *it->second;
  }

  void set_level(Level level) {
    std::lock_guard lk(m_);
    level_ = level;
    for (auto& [name, logger] : loggers_) logger->set_level(level);
  }
  Level level() const noexcept { return level_.load(); }

  void set_sink(spdlog::sink_ptr sink) {
    std::lock_guard lk(m_);
    sink_ = std::move(sink);
    for (auto& [name, logger] : loggers_) {
      logger->sinks().assign(1, sink_);
      logger->set_pattern("[%H:%M:%S.%e] [%n] [%l] %v");
    }
  }

 private:
  std::mutex m_;
  spdlog::sink_ptr sink_ = std::make_shared<spdlog::sinks::stderr_sink_mt>();
  std::map<std::string, std::shared_ptr<spdlog::logger>, std::less<>> loggers_;
  std::atomic<Level> level_{Level::warn};
};

Registry& registry() {
  static Registry r;
  return r;
}

}  // namespace

std::optional<Level> parse_level(std::string_view name) noexcept {
  for (const auto& [n, level] : kLevels)
    if (n == name) return level;
  return std::nullopt;
}

std::string_view level_name(Level level) noexcept {
  for (const auto& [n, l] : kLevels)
    if (l == level) return n;
  return "unknown";
}

Expected<Level, Error> level_from_environment(const char* rig_log_level, const char* rig_link_trace) {
  if (rig_log_level && *rig_log_level) {
    if (auto level = parse_level(rig_log_level)) return *level;
    return unexpected(make_error(ErrorKind::usage, fmt::format("RIG_LOG_LEVEL={} is no log level (expected one of {})",
                                                               rig_log_level, kLevelNames)));
  }
  if (rig_link_trace && *rig_link_trace && std::string_view(rig_link_trace) != "0") return Level::trace;
  return Level::warn;
}

spdlog::logger& get(std::string_view name) { return registry().get(name); }
void set_level(Level level) { registry().set_level(level); }
Level level() noexcept { return registry().level(); }
void set_sink(spdlog::sink_ptr sink) { registry().set_sink(std::move(sink)); }

}  // namespace drivers::logging
