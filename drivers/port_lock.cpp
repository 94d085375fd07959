#include "drivers/port_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <climits>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "drivers/detail/fd_io.hpp"

namespace drivers {

namespace {

using detail::errno_text;

// A per-user folder we create ourselves must be ours and private (no symlink planted by someone
// else, no group/world write that would let another user swap lock files).
Expected<std::string, Error> private_dir(const std::string& dir) {
  if (::mkdir(dir.c_str(), 0700) != 0 && errno != EEXIST)
    return unexpected(make_error(errno == EACCES ? ErrorKind::permission : ErrorKind::io,
                                 fmt::format("cannot create the lock folder {}: {} (RIG_LOCK_DIR chooses another)", dir,
                                             errno_text(errno))));
  struct stat st {};
  if (::lstat(dir.c_str(), &st) != 0)
    return unexpected(make_error(ErrorKind::io, fmt::format("lock folder {}: {}", dir, errno_text(errno))));
  if (!S_ISDIR(st.st_mode) || st.st_uid != ::geteuid() || (st.st_mode & 022) != 0)
    return unexpected(make_error(ErrorKind::permission,
                                 fmt::format("unsafe lock folder {}: it must be a directory owned by uid {} and writable "
                                             "only by it (found {}, uid {}, mode {:o}); remove it or set RIG_LOCK_DIR",
                                             dir, ::geteuid(), S_ISLNK(st.st_mode) ? "a symlink" : S_ISDIR(st.st_mode) ? "a directory" : "a file",
                                             st.st_uid, st.st_mode & 07777)));
  return dir;
}

std::string read_small_file(const std::string& path, std::size_t max) {
  std::ifstream f(path, std::ios::binary);
  std::string s(max, '\0');
  f.read(s.data(), static_cast<std::streamsize>(max));
  s.resize(static_cast<std::size_t>(f.gcount()));
  return s;
}

// "rig run scenarios/paper.toml" from /proc/PID/cmdline (NUL-separated arguments; the
// executable by its name, not its folder).
std::string command_of(long pid) {
  std::string raw = read_small_file(fmt::format("/proc/{}/cmdline", pid), 256);
  const auto first_end = std::min(raw.find('\0'), raw.size());
  std::string exe = raw.substr(0, first_end);
  if (const auto slash = exe.rfind('/'); slash != std::string::npos) exe = exe.substr(slash + 1);
  std::string rest = first_end < raw.size() ? raw.substr(first_end + 1) : std::string();
  for (char& c : rest)
    if (c == '\0') c = ' ';
  while (!rest.empty() && rest.back() == ' ') rest.pop_back();
  return rest.empty() ? exe : exe + " " + rest;
}

long parse_pid(std::string_view text) {
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.front()))) text.remove_prefix(1);
  long pid = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), pid);
  if (ec != std::errc() || pid <= 0) return 0;
  return pid;
}

// The PID that holds a flock on the file behind fd, from /proc/locks ("1: FLOCK  ADVISORY  WRITE
// 4242 08:02:1234567 0 EOF"): for a holder that did not write its PID (another tool's flock).
long holder_from_proc_locks(int fd) {
  struct stat st {};
  if (::fstat(fd, &st) != 0) return 0;
  const std::string want = fmt::format("{:02x}:{:02x}:{}", major(st.st_dev), minor(st.st_dev), st.st_ino);
  std::ifstream locks("/proc/locks");
  for (std::string line; std::getline(locks, line);) {
    std::istringstream in(line);
    std::string id, type, mode, access, pid, dev;
    in >> id >> type;
    if (type == "->") continue;  // a waiter, not the holder
    in >> mode >> access >> pid >> dev;
    if (type == "FLOCK" && dev == want) return parse_pid(pid);
  }
  return 0;
}

long holder_pid(int fd) {
  char buf[32] = {};
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  if (n > 0) {
    if (const long pid = parse_pid(std::string_view(buf, static_cast<std::size_t>(n)))) return pid;
  }
  return holder_from_proc_locks(fd);
}

}  // namespace

Expected<std::string, Error> lock_directory() {
  if (const char* dir = std::getenv("RIG_LOCK_DIR"); dir && *dir) {
    // Chosen by the lab (maybe a shared, setgid folder): used as it is, created if missing.
    if (::mkdir(dir, 0775) != 0 && errno != EEXIST)
      return unexpected(make_error(errno == EACCES ? ErrorKind::permission : ErrorKind::io,
                                   fmt::format("RIG_LOCK_DIR={}: cannot create it: {}", dir, errno_text(errno))));
    struct stat st {};
    if (::stat(dir, &st) != 0 || !S_ISDIR(st.st_mode))
      return unexpected(make_error(ErrorKind::io, fmt::format("RIG_LOCK_DIR={} is not a directory", dir)));
    return std::string(dir);
  }
  if (const char* xdg = std::getenv("XDG_RUNTIME_DIR"); xdg && *xdg == '/') {
    struct stat st {};
    if (::stat(xdg, &st) == 0 && S_ISDIR(st.st_mode)) return private_dir(std::string(xdg) + "/rig");
  }
  return private_dir(fmt::format("/tmp/rig-locks-{}", ::geteuid()));
}

std::string lock_file_name(const std::string& key) {
  std::string name = "rig-";
  for (const char c : key) {
    const auto u = static_cast<unsigned char>(c);
    if (std::isalnum(u) || c == '.' || c == '-') name += c;
    else if (c == '/') name += '_';
    else name += fmt::format("%{:02X}", u);
  }
  if (name.size() > 200) {
    // NAME_MAX is 255: keep a readable head and make the rest unique with a hash (FNV-1a).
    std::uint64_t h = 1469598103934665603ull;
    for (const char c : key) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
    name = fmt::format("{}~{:016x}", name.substr(0, 160), h);
  }
  return name + ".lock";
}

std::string device_lock_key(const std::string& path) {
  char resolved[PATH_MAX];
  const char* p = ::realpath(path.c_str(), resolved) ? resolved : path.c_str();
  return std::string("tty") + p;
}

std::string network_lock_key(const std::string& host, const std::string& port) {
  std::string h = host;
  if (h.size() > 2 && h.front() == '[' && h.back() == ']') h = h.substr(1, h.size() - 2);
  for (char& c : h) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  std::string p = port;
  unsigned long value = 0;
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
  if (ec == std::errc() && end == port.data() + port.size()) p = std::to_string(value);  // "04001" is 4001
  return fmt::format("net/{}:{}", h, p);
}

PortLock::PortLock(PortLock&& other) noexcept : fd_(other.fd_), path_(std::move(other.path_)) { other.fd_ = -1; }

PortLock& PortLock::operator=(PortLock&& other) noexcept {
  if (this != &other) {
    release();
    fd_ = other.fd_;
    path_ = std::move(other.path_);
    other.fd_ = -1;
  }
  return *this;
}

void PortLock::release() noexcept {
  if (fd_ < 0) return;
  // Unlink while still holding the lock, so no one can lock this inode and believe it is the
  // current file; an opener that already has it open re-checks the inode after flock().
  ::unlink(path_.c_str());
  ::close(fd_);
  fd_ = -1;
}

Expected<PortLock, Error> PortLock::acquire(const std::string& key, const std::string& port_label) {
  auto dir = lock_directory();
  if (!dir) return unexpected(dir.error());
  const std::string path = *dir + "/" + lock_file_name(key);
  for (int attempt = 0; attempt < 16; ++attempt) {
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_NOFOLLOW | O_CLOEXEC, 0664);
    if (fd < 0) {
      const int err = errno;
      return unexpected(make_error(err == EACCES || err == EPERM ? ErrorKind::permission : ErrorKind::io,
                                   fmt::format("port {}: cannot open its lock file {}: {}", port_label, path, errno_text(err))));
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      if (err != EWOULDBLOCK) {
        ::close(fd);
        return unexpected(make_error(ErrorKind::io, fmt::format("port {}: flock {}: {}", port_label, path, errno_text(err))));
      }
      const long pid = holder_pid(fd);
      ::close(fd);
      std::string who;
      if (pid == 0) who = "held by another process (PID unknown)";
      else if (pid == ::getpid()) who = fmt::format("held by PID {} (this process: the port is already open here)", pid);
      else {
        const std::string cmd = command_of(pid);
        who = cmd.empty() ? fmt::format("held by PID {}", pid) : fmt::format("held by PID {} ({})", pid, cmd);
      }
      return unexpected(make_busy_error(fmt::format("port {} busy, {}; lock file {}", port_label, who, path), pid));
    }
    // Locked - but is it still the file at `path`? A holder releasing between our open() and
    // flock() unlinked it; then someone else may lock a new file there. Retry on a mismatch.
    struct stat held {}, now {};
    if (::fstat(fd, &held) == 0 && ::stat(path.c_str(), &now) == 0 && held.st_dev == now.st_dev &&
        held.st_ino == now.st_ino) {
      const std::string pid = fmt::format("{}\n", ::getpid());
      if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
        // Not fatal: the lock holds; a refused opener falls back to /proc/locks for the PID.
      }
      return PortLock(fd, path);
    }
    ::close(fd);
  }
  return unexpected(make_error(ErrorKind::io, fmt::format("port {}: lock file {} keeps changing under us", port_label, path)));
}

}  // namespace drivers
