// `rig linkfault --from PORT --to PORT [faults]`: a bench proxy that damages the line between
// the host and a board on purpose (seeded), in both directions, until SIGINT/SIGTERM; prints its
// counters at exit. `--from pty` creates a new pty and prints its path: point the rig at it.
#include <signal.h>

#include <atomic>
#include <memory>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "drivers/fault_injector.hpp"
#include "drivers/link_proxy.hpp"
#include "drivers/open_transport.hpp"
#include "drivers/pty_endpoint.hpp"
#include "rig/cli/command.hpp"
#include "rig/cli/flag_checks.hpp"
#include "rig/support/errors.hpp"

// Named per command so the commands compile as one unity source (rig/cli/CMakeLists.txt).
namespace rig_cmd_linkfault {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop = true; }

struct Opts {
  std::string from, to;
  drivers::DirectionFaults line;  // both directions, as a scenario's [link.faults]
  unsigned long long seed = 1;
  unsigned baud = 115200;
  bool json = false;
};

std::unique_ptr<drivers::Transport> open_side(const std::string& port, const Opts& o, const char* option) {
  if (port == "pty") {
    auto pty = std::make_unique<drivers::PtyEndpoint>();
    if (auto rc = pty->open(); !rc) throw rig::InputError(option, rc.error().message);
    fmt::print("{}\n", pty->slave_path());  // first stdout line: the path to point the rig at
    std::fflush(stdout);
    return pty;
  }
  drivers::PortOptions po;
  po.serial.baud = o.baud;
  auto t = drivers::open_transport(port, po);
  if (!t) {
    if (t.error().kind == drivers::ErrorKind::usage) throw rig::InputError(option, t.error().message);
    throw std::runtime_error(t.error().message);
  }
  return std::move(*t);
}

void check_p(const char* name, double p) {
  if (!(p >= 0 && p <= 1)) throw rig::InputError(name, fmt::format("probability {} is not in [0, 1]", p));
}

int run(const Opts& o) {
  const drivers::DirectionFaults& f = o.line;
  check_p("--corrupt", f.corrupt_byte_p);
  check_p("--drop-bytes", f.drop_byte_p);
  check_p("--drop-frames", f.drop_frame_p);
  check_p("--dup", f.dup_frame_p);
  if ((f.stall_at_frame >= 0) != (f.stall_ms > 0))
    throw rig::InputError("--stall-at-frame", "--stall-at-frame and --stall-ms go together");

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  auto from = open_side(o.from, o, "--from");
  drivers::FaultInjector to(open_side(o.to, o, "--to"), drivers::FaultPlan::both(f), o.seed);
  fmt::print(stderr, "linkfault: {} <-> {}; Ctrl-C to stop\n", from->describe(), to.describe());
  const drivers::ProxyResult r = drivers::run_proxy(*from, to, g_stop);
  const nlohmann::json report{{"ended_by", r.ended_by},
                              {"bytes_from_to", r.bytes_a_to_b},
                              {"bytes_to_from", r.bytes_b_to_a},
                              {"to_board", to.to_board_counters().to_json()},
                              {"from_board", to.from_board_counters().to_json()}};
  if (o.json) {
    fmt::print("{}\n", report.dump(2));
  } else {
    fmt::print(stderr, "linkfault: ended: {}\n", r.ended_by);
    for (const char* dir : {"to_board", "from_board"}) {
      const auto& c = report[dir];
      fmt::print(stderr, "  {:<10} bytes in {} out {}, corrupted {}, dropped {}, frames {} (dropped {}, duplicated {}), stalls {} ({} bytes lost)\n",
                 dir, c["bytes_in"].get<std::uint64_t>(), c["bytes_out"].get<std::uint64_t>(),
                 c["bytes_corrupted"].get<std::uint64_t>(), c["bytes_dropped"].get<std::uint64_t>(),
                 c["frames"].get<std::uint64_t>(), c["frames_dropped"].get<std::uint64_t>(),
                 c["frames_duplicated"].get<std::uint64_t>(), c["stalls"].get<std::uint64_t>(),
                 c["bytes_lost_in_stall"].get<std::uint64_t>());
    }
  }
  return g_stop ? rig::kExitOk : rig::kExitError;
}

const bool registered = rig::cli::register_command(
    {75, "linkfault", "Proxy between two ports that injects seeded line faults (bench use)", [](CLI::App& sub) -> rig::cli::Runner {
       auto o = std::make_shared<Opts>();
       sub.add_option("--from", o->from, "host side: a port, or 'pty' to create one (its path is printed)")->required();
       sub.add_option("--to", o->to, "board side: a port (" + drivers::port_forms_list() + ")")->required();
       sub.add_option("--corrupt", o->line.corrupt_byte_p, "probability that a byte is corrupted");
       sub.add_option("--drop-bytes", o->line.drop_byte_p, "probability that a byte is dropped");
       sub.add_option("--drop-frames", o->line.drop_frame_p, "probability that a frame (through its 0x00) is dropped");
       sub.add_option("--dup", o->line.dup_frame_p, "probability that a frame is duplicated");
       sub.add_option("--delay-ms", o->line.delay_ms, "delay added to every chunk, ms")->check(rig::cli::integer_in<int>(0));
       sub.add_option("--stall-at-frame", o->line.stall_at_frame, "frame number (each direction) at which the line goes dead")
           ->check(rig::cli::integer_in<long long>(-1));
       sub.add_option("--stall-ms", o->line.stall_ms, "how long the line stays dead, ms")->check(rig::cli::integer_in<int>(0));
       sub.add_option("--seed", o->seed, "fault RNG seed (runs are reproducible)")->check(rig::cli::integer_in<unsigned long long>());
       sub.add_option("--baud", o->baud, "baud rate for serial/tty ports (default 115200)")->check(rig::cli::integer_in<unsigned>(50, 12000000));
       sub.add_flag("--json", o->json, "print the counters as JSON on stdout at exit");
       return [o] { return run(*o); };
     }});

}  // namespace
}  // namespace rig_cmd_linkfault
