// PortLock: one rig process per board port on this host. An advisory flock(2) on a lock file
// named after the port, taken before the port is opened (opening a tty can toggle DTR and reset
// a board someone else is running) and held until the transport closes. A second rig process
// asking for the same port gets ErrorKind::busy with the holder's PID in Error::holder_pid:
// "port /dev/ttyUSB0 busy, held by PID 4242 (rig run scenarios/paper.toml)".
//
// Keys: device_lock_key() for ttys and serial ports (the resolved path: /dev/serial/by-id/...
// and /dev/ttyUSB0 are one port; pty:/dev/pts/3 and /dev/pts/3 too); network_lock_key() for
// tcp:// and rfc2217:// (one HOST:PORT is one exported port whatever the scheme; the host name is
// compared as written, lower-cased: "localhost" and "127.0.0.1" are two keys).
//
// Directory (lock_directory()): $RIG_LOCK_DIR if set (a lab can point every user at one shared,
// group-writable folder); else $XDG_RUNTIME_DIR/rig; else /tmp/rig-locks-UID, created 0700 and
// refused if it is a symlink, someone else's, or group/world-writable. Without RIG_LOCK_DIR the
// lock therefore coordinates one user's processes (the CI user, the bench user); across users
// TIOCEXCL (set by the tty and serial transports) keeps a second opener off a real tty.
//
// Lock files hold the holder's PID (written after the lock is taken; /proc/locks is the fallback
// when the file is empty) and are unlinked on release while still locked; an opener that raced
// with the unlink sees a different inode at the path and retries. The descriptor is O_CLOEXEC so
// a spawned child (the emulator) never inherits the lock.
#pragma once

#include <string>

#include "drivers/errors.hpp"
#include "drivers/expected.hpp"

namespace drivers {

class PortLock {
 public:
  PortLock() = default;  // holds nothing
  ~PortLock() { release(); }
  PortLock(PortLock&& other) noexcept;
  PortLock& operator=(PortLock&& other) noexcept;
  PortLock(const PortLock&) = delete;
  PortLock& operator=(const PortLock&) = delete;

  // Takes the lock for `key` without waiting. `port_label` names the port in messages.
  // Errors: busy (held by another process, or another open of this process: holder_pid set when
  // known), permission / io (the lock directory or file cannot be made).
  static Expected<PortLock, Error> acquire(const std::string& key, const std::string& port_label);

  void release() noexcept;
  bool held() const noexcept { return fd_ >= 0; }
  const std::string& file() const noexcept { return path_; }

 private:
  PortLock(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  int fd_ = -1;
  std::string path_;
};

// The folder lock files live in, created if missing (see above).
Expected<std::string, Error> lock_directory();
// The file name (no folder) for a key: readable and injective ('/' -> '_', other characters
// outside [A-Za-z0-9.-] -> %XX), e.g. "rig-tty_dev_ttyUSB0.lock".
std::string lock_file_name(const std::string& key);
std::string device_lock_key(const std::string& path);
std::string network_lock_key(const std::string& host, const std::string& port);

}  // namespace drivers
