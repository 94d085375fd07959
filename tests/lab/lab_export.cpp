// lab_export: a board exported as a lab exports it (vc33-emu on a pty behind Debian's ser2net on
// 127.0.0.1, a free port), for scripts that need one - the labgrid example's CTest driver.
//
//   lab_export --emulator PATH [--protocol raw|rfc2217] [--baud N] [--dir DIR] [--ser2net-config FILE]
//
// --ser2net-config: serve with this ser2net.yaml (e.g. lab/labgrid/ser2net.yaml) instead of a
// generated one; its first connection is pointed at the emulator's pty, 127.0.0.1 and a free
// port (--protocol is then whatever its accepter says).
//
// Prints one JSON line once ser2net listens:
//   {"host": "127.0.0.1", "port": 40123, "protocol": "rfc2217", "speed": 2000000, "pty": "/dev/pts/4"}
// then serves until its stdin reaches end of file (the caller closed it, or died) or it gets
// SIGTERM/SIGINT; then it stops ser2net and the emulator and exits 0. It also dies with its
// parent (PR_SET_PDEATHSIG), and its children die with it (lab_fixture.hpp).
// Exit codes: 0 served and stopped; 2 bad arguments; 3 the export did not come up.
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include "lab_fixture.hpp"

namespace {

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

int usage(const char* why) {
  std::fprintf(stderr,
               "lab_export: %s\nusage: lab_export --emulator PATH [--protocol raw|rfc2217] [--baud N] [--dir DIR] "
               "[--ser2net-config FILE]\n", why);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  ::prctl(PR_SET_PDEATHSIG, SIGTERM);  // our caller died: stop (and take the children along)
  lab_test::ExportOptions o;
  std::string dir;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return usage(("missing value after " + a).c_str());
    const std::string v = argv[++i];
    if (a == "--emulator") {
      o.emulator = v;
    } else if (a == "--protocol") {
      if (v != "raw" && v != "rfc2217") return usage("--protocol is raw or rfc2217");
      o.protocol = v == "raw" ? lab_test::Protocol::raw : lab_test::Protocol::rfc2217;
    } else if (a == "--baud") {
      char* end = nullptr;
      errno = 0;
      const unsigned long b = std::strtoul(v.c_str(), &end, 10);
      if (errno || !end || *end || b < 50 || b > 4000000) return usage("--baud is a number from 50 to 4000000");
      o.baud = static_cast<unsigned>(b);
    } else if (a == "--dir") {
      dir = v;
    } else if (a == "--ser2net-config") {
      o.config_template = v;
    } else {
      return usage(("unknown option " + a).c_str());
    }
  }
  if (o.emulator.empty()) return usage("--emulator is required");
  namespace fs = std::filesystem;
  const bool own_dir = dir.empty();
  if (own_dir) dir = (fs::temp_directory_path() / ("rig-lab-export-" + std::to_string(::getpid()))).string();
  std::error_code ec;
  fs::create_directories(dir, ec);
  o.dir = dir;

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  ::sigaction(SIGTERM, &sa, nullptr);
  ::sigaction(SIGINT, &sa, nullptr);
  ::signal(SIGPIPE, SIG_IGN);

  int code = 0;
  try {
    lab_test::Ser2netExport exp(o);
    std::printf("{\"host\": \"127.0.0.1\", \"port\": %d, \"protocol\": \"%s\", \"speed\": %u, \"pty\": \"%s\"}\n", exp.port(),
                exp.protocol() == lab_test::Protocol::raw ? "raw" : "rfc2217", o.baud, exp.pty().c_str());
    std::fflush(stdout);
    while (!g_stop) {
      pollfd p{STDIN_FILENO, POLLIN, 0};
      const int r = ::poll(&p, 1, 1000);  // a signal interrupts it at once; the timeout only re-checks the flag
      if (r > 0) {
        char buf[256];
        const ssize_t n = ::read(STDIN_FILENO, buf, sizeof buf);
        if (n == 0 || (n < 0 && errno != EINTR && errno != EAGAIN)) break;  // EOF: the caller is done
      }
      if (!exp.emulator_running()) {
        std::fprintf(stderr, "lab_export: the emulator exited: %s\n", exp.emulator_log().c_str());
        code = 3;
        break;
      }
    }
    exp.stop();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lab_export: %s\n", e.what());
    code = 3;
  }
  if (own_dir) fs::remove_all(dir, ec);
  return code;
}
