// `rig metrics [--markdown] [--unit U]`: the metric registry (rig/core/metric_registry.hpp): every
// metric a run can store, its unit for a signal unit, what it is, and the acceptance keys that
// limit it. `--markdown` prints the table docs/metrics.md carries (a test keeps them equal).
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "rig/cli/command.hpp"
#include "rig/core/metric_registry.hpp"
#include "rig/support/errors.hpp"

// Named per command so the commands compile as one unity source (rig/cli/CMakeLists.txt).
namespace rig_cmd_metrics {
namespace {

struct MetricsOpts {
  bool markdown = false;
  std::string unit = rig::core::kDefaultSignalUnit;
};

int list_metrics(const MetricsOpts& o) {
  using namespace rig::core;
  if (o.markdown) {
    fmt::print("{}", metrics_markdown());
    return rig::kExitOk;
  }
  fmt::print("{:<28} {:<12} {:<14} {:<16} {}\n", "metric", "group", "unit", "computed on", "acceptance keys");
  for (const auto& m : metric_registry()) {
    std::string keys;
    for (const auto& k : m.keys) keys += (keys.empty() ? "" : ", ") + std::string(k.key);
    fmt::print("{:<28} {:<12} {:<14} {:<16} {}\n", m.name, to_string(m.group), unit_for(m.unit, o.unit).text,
               to_string(m.segment), keys.empty() ? "-" : keys);
  }
  return rig::kExitOk;
}

const bool registered = rig::cli::register_command(
    {36, "metrics", "List every metric a run can store: unit, group, what it is, the keys that limit it",
     [](CLI::App& sub) -> rig::cli::Runner {
       auto o = std::make_shared<MetricsOpts>();
       sub.add_flag("--markdown", o->markdown, "print the table of docs/metrics.md (generated from the registry)");
       sub.add_option("--unit", o->unit, "signal unit the units are given for")->capture_default_str();
       return [o] { return list_metrics(*o); };
     }});

}  // namespace
}  // namespace rig_cmd_metrics
