// Error values and the exception of the drivers module. drivers/ knows nothing of rig/, so it
// carries its own: an Error (kind + human message) for Expected results, and LinkError, the
// exception thrown when a caller asks for a value that is not there (Expected::value()).
#pragma once

#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>

namespace drivers {

struct LinkStats;  // drivers/link_protocol.hpp

enum class ErrorKind {
  none,
  usage,             // a port string or option the drivers do not understand
  not_found,         // no such device / host / executable
  busy,              // port held by another process (Error::holder_pid says which, when known)
  permission,        // no access rights to the device
  bad_config,        // the port refused a setting (baud, parity...), or the board refused CONFIGURE
  io,                // an OS-level read/write/ioctl failure
  timeout,           // nothing arrived in time
  closed,            // the peer went away (EOF, EIO on a pty, board process died)
  protocol,          // the board answered something the protocol does not allow
  version_mismatch,  // the board speaks another protocol version
  board_reset,       // the board rebooted or lost its configuration during a run
  spawn,             // the emulator process could not be started
};

std::string_view to_string(ErrorKind kind) noexcept;

class LinkError : public std::runtime_error {
 public:
  LinkError(ErrorKind kind, const std::string& message, long holder_pid = 0)
      : std::runtime_error(message), kind_(kind), holder_pid_(holder_pid) {}
  ErrorKind kind() const noexcept { return kind_; }
  long holder_pid() const noexcept { return holder_pid_; }  // busy: see Error::holder_pid

 private:
  ErrorKind kind_;
  long holder_pid_;
};

struct Error {
  ErrorKind kind = ErrorKind::none;
  std::string message;  // says what happened and where (device, sample index...)
  long holder_pid = 0;  // busy: the process holding the port, when known (0 = unknown)
  // Context of a failed LinkSession::stream(): the run's statistics, among them samples_done
  // (output words [0, samples_done) are valid) and the events. Null for every other error.
  std::shared_ptr<const LinkStats> link_stats = nullptr;  // (initialised: Error{kind, message} stays warning-free)

  LinkError as_exception() const { return LinkError(kind, message, holder_pid); }
};

inline Error make_error(ErrorKind kind, std::string message) { return Error{kind, std::move(message), 0, nullptr}; }
inline Error make_busy_error(std::string message, long holder_pid) {
  return Error{ErrorKind::busy, std::move(message), holder_pid, nullptr};
}

}  // namespace drivers
