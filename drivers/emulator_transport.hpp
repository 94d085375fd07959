// EmulatorTransport: spawns `vc33-emu --pty [args...]`, reads the pty path from its first
// stdout line, and talks to it through a TtyTransport (or, with use_tcp, spawns
// `vc33-emu --tcp ADDRESS` (127.0.0.1:0 by default), reads tcp://HOST:PORT, parsed as a --port
// string, and connects a TcpTransport).
//
// The child's stderr goes through a pipe: what it writes before its address line is held back
// and, if it fails to start (an argument error, exit 2), quoted in the error; once it runs, its
// stderr (that early part first) is copied to ours, as if inherited.
//
// Ownership: owns the child process. close() (and the destructor, also during stack unwinding)
//   sends SIGTERM, waits up to terminate_grace_ms, then SIGKILLs and reaps it: no orphan, ever.
//   The child additionally gets PR_SET_PDEATHSIG(SIGKILL), so it dies if the rig dies. Linux
//   delivers that signal when the *thread* that forked exits: open() the transport from a
//   thread that lives as long as the transport.
// Blocking: open() waits up to start_timeout_ms for the path line; read()/write() as TtyTransport.
// Threading: one reader + one writer thread after open(); open/close from one thread.
#pragma once

#include <sys/types.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "drivers/transport.hpp"

namespace drivers {

struct EmulatorOptions {
  std::string executable;           // empty: $RIG_EMULATOR, else vc33-emu next to /proc/self/exe
  std::vector<std::string> args;    // passed through after --pty, e.g. {"--arith", "ieee32", "--baud", "115200"}
  bool use_tcp = false;             // --tcp tcp_address and a TcpTransport instead of --pty and a tty
  int start_timeout_ms = 5000;
  int terminate_grace_ms = 1000;
  std::string tcp_address = "127.0.0.1:0";  // with use_tcp: where it listens, e.g. "[::1]:0"
};

// Resolves the emulator executable as documented above; error names every place it looked.
Expected<std::string, Error> find_emulator(const std::string& explicit_path);

class EmulatorTransport final : public Transport {
 public:
  explicit EmulatorTransport(EmulatorOptions options = {});
  ~EmulatorTransport() override;

  OpenResult open() override;
  void close() noexcept override;
  bool is_open() const noexcept override;
  IoResult write(std::span<const std::uint8_t> bytes, int timeout_ms) override;
  IoResult read(std::span<std::uint8_t> buffer, int timeout_ms) override;
  std::string describe() const override;

  // The child's pid while it runs (-1 otherwise) - for tests that check it is gone.
  pid_t pid() const noexcept { return pid_; }
  // The pty slave path (or tcp://HOST:PORT) the emulator printed.
  const std::string& pty_path() const noexcept { return pty_path_; }
  // The child's exit status after close(): exit code, or 128 + signal; nullopt if never started.
  std::optional<int> exit_status() const noexcept { return exit_status_; }

 private:
  void stop_child() noexcept;

  EmulatorOptions opt_;
  std::string exe_;
  std::string pty_path_;
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  std::optional<int> exit_status_;
  std::unique_ptr<Transport> tty_;
  struct Drain;
  std::unique_ptr<Drain> drain_;
  struct StderrRelay;
  std::unique_ptr<StderrRelay> stderr_;
  std::string held_stderr_;  // what a child that failed to start wrote to stderr
};

}  // namespace drivers
