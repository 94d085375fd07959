// TtyTransport: any POSIX tty (pseudo-terminals above all: /dev/pts/N, the emulator's --pty)
// through Boost.Asio's posix::stream_descriptor, in raw mode at a given baud rate.
// libserialport 0.1.1 cannot open ptys on Linux (it needs a sysfs entry and issues ioctls ptys
// refuse), hence this class.
//
// Exclusive use (open() by path only): the port lock (port_lock.hpp) is taken before the tty is
// opened, and TIOCEXCL is set on it (cleared again in close()), so a second rig process gets
// ErrorKind::busy with the holder's PID and any other program EBUSY.
//
// Ownership: owns the descriptor from open() (or the one adopted by from_fd()) until close().
// Blocking: open() does not block (O_NONBLOCK); read()/write() wait in poll(2) for at most
//   their timeout. Threading: one reader + one writer thread (see transport.hpp).
#pragma once

#include <memory>
#include <string>

#include "drivers/transport.hpp"

namespace drivers {

struct TtySettings {
  unsigned baud = 115200;  // the pty ignores it; a real tty gets it via cfsetspeed()
};

class TtyTransport final : public Transport {
 public:
  explicit TtyTransport(std::string path, TtySettings settings = {});
  // Adopts an already-open descriptor (e.g. a pty master); `label` goes into describe().
  // `make_raw` applies raw termios (not wanted on a pty master whose slave is configured).
  static std::unique_ptr<TtyTransport> from_fd(int fd, std::string label, bool make_raw);
  ~TtyTransport() override;

  OpenResult open() override;
  void close() noexcept override;
  bool is_open() const noexcept override;
  IoResult write(std::span<const std::uint8_t> bytes, int timeout_ms) override;
  IoResult read(std::span<std::uint8_t> buffer, int timeout_ms) override;
  std::string describe() const override;

  const std::string& path() const noexcept { return path_; }

 private:
  struct Impl;
  std::string path_;
  TtySettings settings_;
  std::unique_ptr<Impl> impl_;
};

// Puts a tty fd into raw 8N1 mode at `baud` (no echo, no line editing, no flow control; the
// settings of hostio::make_raw). Returns an empty string on success, else what failed.
std::string make_tty_raw(int fd, unsigned baud);

}  // namespace drivers
