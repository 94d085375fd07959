// vc33-emu: a TMS320VC33 board emulator. Runs the real board firmware (dsp-bridge/firmware) with
// the filter core in a selectable arithmetic, over a pseudo-terminal or TCP. docs/emulator.md.
#include <cstdio>
#include <map>
#include <stdexcept>
#include <vector>
#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include "board.hpp"
#include "hostio/tcp.hpp"
#include "link.hpp"

namespace {

// "MAJOR.MINOR" -> major << 16 | minor
bool parse_fw_version(const std::string& text, std::uint32_t& out) {
  unsigned major = 0, minor = 0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%u.%u%c", &major, &minor, &tail) != 2 || major > 0xFFFF ||
      minor > 0xFFFF) {
    return false;
  }
  out = (major << 16) | minor;
  return true;
}

// "HOST:PORT", "[IPv6]:PORT", ":PORT" or "PORT"; the host defaults to loopback. Empty on
// success, else what is wrong.
std::string parse_tcp(const std::string& text, std::string& host, std::uint16_t& port) {
  const hostio::HostPort hp = hostio::split_host_port(text, /*allow_port_only=*/true);
  if (!hp.error.empty()) return hp.error;
  unsigned long value = 0;
  char tail = 0;
  if (hp.port.empty() || hp.port.find_first_not_of("0123456789") != std::string::npos ||
      std::sscanf(hp.port.c_str(), "%lu%c", &value, &tail) != 1 || value > 65535)
    return "\"" + hp.port + "\" is not a TCP port number (0 to 65535)";
  if (!hp.host.empty()) host = hp.host;
  port = static_cast<std::uint16_t>(value);
  return {};
}

// The arithmetics --arith takes, by their float formats' names.
std::vector<std::string> arith_names() {
  std::vector<std::string> names;
  for (const vc33::Arith a : {vc33::Arith::c3x, vc33::Arith::ieee32, vc33::Arith::dbl}) names.emplace_back(vc33::arith_name(a));
  return names;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vc33-emu: TMS320VC33 gyro-filter board emulator (runs the board firmware on the host)"};
  vc33::BoardOptions board;
  vc33::LinkOptions link;
  std::string tcp, arith = "c3x", fw_version = "1.0", log_level = "info";
  std::vector<std::string> defects;

  auto* pty_opt = app.add_flag("--pty", link.use_pty,
                               "serve on a new pseudo-terminal; its slave path is stdout's first line");
  auto* tcp_opt = app.add_option("--tcp", tcp,
                                 "serve on TCP HOST:PORT (HOST: a name, an IPv4 address or [IPv6]; defaults to "
                                 "127.0.0.1, loopback only; PORT 0 picks a free port); stdout's first line is "
                                 "tcp://ADDRESS:PORT (tcp://[::1]:PORT for IPv6). "
                                 "One client at a time; the board keeps its state across clients");
  pty_opt->excludes(tcp_opt);
  app.add_option("--arith", arith, "filter arithmetic: c3x (bit-exact C3x model), ieee32, double")
      ->check(CLI::IsMember(arith_names()))
      ->capture_default_str();
  app.add_option("--board-id", board.board_id, "board id reported in HELLO")->capture_default_str();
  app.add_option("--fw-version", fw_version, "firmware version MAJOR.MINOR reported in HELLO")
      ->capture_default_str();
  app.add_option("--boot-count", board.boot_count, "boot_count of the first boot (+1 per simulated reset)")
      ->capture_default_str();
  app.add_option("--baud", link.baud,
                 "pace the line like a UART at this rate, 8N1 (baud/10 bytes/s each way); 0 = unpaced")
      ->capture_default_str();
  app.add_option("--boot-banner", board.boot_banner,
                 "text the board prints at every boot before its HELLO (exercises resynchronisation)");
  app.add_option("--cpu-hz", board.cpu_hz,
                 "CPU clock in Hz, reported in HELLO; the cycle budget is cpu_hz/2 instruction cycles/s (VC33: 150 MHz = 75 MIPS)")
      ->capture_default_str();
  app.add_option("--sample-rate-hz", board.sample_rate_hz, "sample rate for the cycle-budget report")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--log-level", log_level, "stderr log level: trace (every frame), debug, info, warn, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
  app.add_option("--exit-after-frames", board.exit_after_frames,
                 "answer N received frames, then exit 0 (0 = never)");
  app.add_option("--die-after-samples", board.die_after_samples,
                 "die (exit 3) while filtering the batch that reaches N samples in total; its reply is lost "
                 "(0 = never)");
  app.add_option("--reset-after-samples", board.reset_after_samples,
                 "once, reset the board while filtering the batch that reaches N samples since boot: reply "
                 "lost, state lost, boot banner and unsolicited HELLO with boot_count + 1 (0 = never)");
  app.add_option("--defect", defects,
                 "run as a defective board: NAME[:PARAM], repeatable or comma-separated (list below)")
      ->delimiter(',');
  app.add_option("--defect-seed", board.defects.seed, "seed of the sporadic defect's choice of samples")
      ->capture_default_str();
  app.add_flag("--realtime", board.realtime,
               "the board takes real time to compute: a request's reply leaves no earlier than its "
               "modelled cycles / (cpu_hz/2) after the CPU could start it (requests queue)");
  app.footer(vc33::defect_help() +
             "\nExit codes: 0 SIGINT or SIGTERM, --exit-after-frames reached, --help, --version; 2 bad usage, or the link "
             "could not be set up or failed; 3 --die-after-samples reached (a simulated board death).");
  app.set_version_flag("--version", std::string(VC33_EMU_VERSION));

  try {
    app.parse(argc, argv);
    if (!link.use_pty && tcp.empty()) throw CLI::RequiredError("--pty or --tcp");
    if (!tcp.empty()) {
      if (const std::string why = parse_tcp(tcp, link.tcp_host, link.tcp_port); !why.empty())
        throw CLI::ValidationError("--tcp", "expected HOST:PORT, got '" + tcp + "': " + why);
    }
    if (!parse_fw_version(fw_version, board.fw_version)) {
      throw CLI::ValidationError("--fw-version", "expected MAJOR.MINOR, got '" + fw_version + "'");
    }
    for (const auto& spec : defects) {
      try {
        vc33::add_defect(board.defects, spec);
      } catch (const std::invalid_argument& e) {
        throw CLI::ValidationError(e.what());
      }
    }
    if (board.defects.ieee_as_c3x && app.count("--arith") != 0 && arith != "c3x") {
      throw CLI::ValidationError("--defect ieee-as-c3x",
                                 "computes in IEEE single and reports C3x; it cannot be combined with --arith " + arith);
    }
    if (board.cpu_hz == 0 && (board.realtime || board.defects.slow_factor > 0.0)) {
      throw CLI::ValidationError("--cpu-hz", "must be > 0 with --realtime or --defect slow");
    }
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : vc33::kEmuExitError;
  }
  board.arith = *vc33::arith_from_name(arith);  // IsMember checked it

  auto log = spdlog::stderr_logger_st("vc33-emu");
  log->set_pattern("[%H:%M:%S.%e] [vc33-emu] [%l] %v");
  log->set_level(spdlog::level::from_str(log_level));
  log->flush_on(spdlog::level::info);

  try {
    vc33::Board b(board, log);
    return vc33::serve(b, link, log);
  } catch (const std::exception& e) {
    log->error("{}", e.what());
    return vc33::kEmuExitError;
  }
}
