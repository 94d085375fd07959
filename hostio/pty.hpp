// Pseudo-terminals and raw ttys for the host (POSIX termios). The emulator serves its board on a
// pty it creates, the drivers' PtyEndpoint creates one for a client, and TtyTransport puts any tty
// into raw mode: all through these functions.
//
// Errors: hostio::Error (errno and the call), std::invalid_argument for a baud rate termios has
// no constant for. Ownership: Fd owns its descriptor. Nothing here blocks except wait_drained.
#pragma once

#include <chrono>
#include <optional>
#include <string>

namespace hostio {

// An owned file descriptor (-1 = none); closed on destruction.
class Fd {
 public:
  Fd() = default;
  explicit Fd(int fd) noexcept : fd_(fd) {}
  Fd(Fd&& o) noexcept : fd_(o.release()) {}
  Fd& operator=(Fd&& o) noexcept;
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() { reset(); }
  int get() const noexcept { return fd_; }
  explicit operator bool() const noexcept { return fd_ >= 0; }
  int release() noexcept;  // gives the descriptor up without closing it
  void reset() noexcept;   // closes it

 private:
  int fd_ = -1;
};

// Raw 8N1 on a tty: cfmakeraw (no echo, no line editing, no CR/LF translation), receiver on,
// modem lines ignored (CLOCAL), no parity, one stop bit, no flow control, VMIN 1 / VTIME 0; the
// line speed set to `baud` if given, else left as it is. `what` names the tty in errors (may be
// empty).
void make_raw(int fd, std::optional<unsigned> baud, const std::string& what);

// A new pseudo-terminal: master and slave open (O_RDWR | O_NOCTTY | O_CLOEXEC), both raw (the
// slave at slave_baud if given). Keeping `slave` open means the line never hangs up while
// clients of slave_path come and go.
struct Pty {
  Fd master;
  Fd slave;
  std::string slave_path;
};
Pty open_pty(std::optional<unsigned> slave_baud = std::nullopt);

// Waits until the reader at the other end has taken what was written towards `slave_fd` (its
// input queue stays empty for 50 ms: bytes written to the master reach that queue a little
// later through the kernel's flip buffer), or until `limit`. Before closing a master: closing
// discards what the reader has not read yet.
void wait_drained(int slave_fd, std::chrono::milliseconds limit);

}  // namespace hostio
