#include "drivers/emulator_transport.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <thread>

#include <fmt/format.h>

#include "drivers/detail/fd_io.hpp"
#include "drivers/open_transport.hpp"
#include "drivers/tcp_transport.hpp"
#include "drivers/tty_transport.hpp"

namespace drivers {

namespace {
using Clock = std::chrono::steady_clock;

bool is_executable(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(path.c_str(), X_OK) == 0;
}
}  // namespace

// Reads and discards the child's stdout after the path line, so a chatty emulator never blocks
// on a full pipe. Ends at EOF (the child exited) or when close() closes the pipe.
struct EmulatorTransport::Drain {
  std::thread thread;
};

// The child's stderr. Until pass_through(), what it writes is held (the last kHeldMax bytes) for
// the error of a failed start; from then on it is copied to our stderr, the held part first.
// Ends at EOF (the child exited).
struct EmulatorTransport::StderrRelay {
  static constexpr std::size_t kHeldMax = 4096;
  int fd = -1;
  std::mutex mutex;
  std::string held;
  bool passing = false;
  std::thread thread;

  explicit StderrRelay(int read_fd) : fd(read_fd) {
    thread = std::thread([this] {
      char buf[512];
      for (;;) {
        const ssize_t n = ::read(fd, buf, sizeof buf);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return;
        std::lock_guard lock(mutex);
        if (passing) {
          write_all(buf, static_cast<std::size_t>(n));
        } else {
          held.append(buf, static_cast<std::size_t>(n));
          if (held.size() > kHeldMax) held.erase(0, held.size() - kHeldMax);
        }
      }
    });
  }
  ~StderrRelay() { finish(); }

  static void write_all(const char* data, std::size_t n) {
    while (n > 0) {
      const ssize_t w = ::write(STDERR_FILENO, data, n);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) return;  // our stderr is gone: drop it
      data += w;
      n -= static_cast<std::size_t>(w);
    }
  }
  void pass_through() {
    std::lock_guard lock(mutex);
    write_all(held.data(), held.size());
    held.clear();
    passing = true;
  }
  // After the child is gone: waits for EOF; what was held, if not passed through.
  std::string finish() {
    if (thread.joinable()) thread.join();
    if (fd >= 0) ::close(fd);
    fd = -1;
    return held;
  }
};

namespace {
// What a failed child wrote to stderr, on one line: "--tcp: expected HOST:PORT ...; Run with ...".
std::string one_line(std::string text) {
  std::string out;
  bool gap = false;
  for (const char c : text) {
    if (c == '\n' || c == '\r') {
      gap = !out.empty();
      continue;
    }
    if (gap) out += "; ";
    gap = false;
    out += c;
  }
  return out;
}
}  // namespace

Expected<std::string, Error> find_emulator(const std::string& explicit_path) {
  std::vector<std::string> tried;
  if (!explicit_path.empty()) {
    if (is_executable(explicit_path)) return explicit_path;
    return unexpected(make_error(ErrorKind::not_found, fmt::format("emulator {} is not an executable file", explicit_path)));
  }
  if (const char* env = std::getenv("RIG_EMULATOR"); env && *env) {
    if (is_executable(env)) return std::string(env);
    return unexpected(make_error(ErrorKind::not_found, fmt::format("RIG_EMULATOR={} is not an executable file", env)));
  }
  std::error_code ec;
  const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const std::string candidate = (self.parent_path() / "vc33-emu").string();
    if (is_executable(candidate)) return candidate;
    tried.push_back(candidate);
  }
  return unexpected(make_error(ErrorKind::not_found,
                               fmt::format("cannot find the vc33-emu emulator: no explicit path, RIG_EMULATOR unset, "
                                           "not at {}",
                                           tried.empty() ? std::string("(no /proc/self/exe)") : tried.front())));
}

EmulatorTransport::EmulatorTransport(EmulatorOptions options) : opt_(std::move(options)) {}

EmulatorTransport::~EmulatorTransport() { close(); }

OpenResult EmulatorTransport::open() {
  if (is_open()) return {};
  auto exe = find_emulator(opt_.executable);
  if (!exe) return unexpected(exe.error());
  exe_ = *exe;
  held_stderr_.clear();

  // Everything the child needs is prepared before fork(): after it, only async-signal-safe calls.
  std::vector<std::string> args{exe_};
  if (opt_.use_tcp) {
    args.push_back("--tcp");
    args.push_back(opt_.tcp_address);
  } else {
    args.push_back("--pty");
  }
  args.insert(args.end(), opt_.args.begin(), opt_.args.end());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);

  int out_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0)
    return unexpected(make_error(ErrorKind::spawn, "pipe: " + detail::errno_text(errno)));
  int err_pipe[2];
  if (::pipe2(err_pipe, O_CLOEXEC) != 0) {
    const int err = errno;
    ::close(out_pipe[0]);
    ::close(out_pipe[1]);
    return unexpected(make_error(ErrorKind::spawn, "pipe: " + detail::errno_text(err)));
  }
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    for (const int fd : {out_pipe[0], out_pipe[1], err_pipe[0], err_pipe[1]}) ::close(fd);
    return unexpected(make_error(ErrorKind::spawn, "fork: " + detail::errno_text(err)));
  }
  if (pid == 0) {
    // Child: die with the parent; if the parent already died, do not start at all.
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    ::dup2(out_pipe[1], STDOUT_FILENO);  // dup2 clears O_CLOEXEC on the new descriptor
    ::dup2(err_pipe[1], STDERR_FILENO);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  pid_ = pid;
  stdout_fd_ = out_pipe[0];
  stderr_ = std::make_unique<StderrRelay>(err_pipe[0]);

  // First stdout line: the pty slave path.
  std::string line;
  const auto deadline = Clock::now() + std::chrono::milliseconds(opt_.start_timeout_ms);
  std::string failure;
  while (failure.empty()) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) {
      failure = fmt::format("no pty path on its stdout within {} ms", opt_.start_timeout_ms);
      break;
    }
    pollfd p{stdout_fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) continue;
    char c = 0;
    const ssize_t n = ::read(stdout_fd_, &c, 1);  // byte by byte: what follows the line is not ours
    if (n == 1) {
      if (c == '\n') break;
      if (line.size() > 4096) failure = "first stdout line too long";
      line.push_back(c);
    } else if (n == 0) {
      failure = "it exited before printing its pty path";
    } else if (errno != EINTR && errno != EAGAIN) {
      failure = "reading its stdout: " + detail::errno_text(errno);
    }
  }
  if (!line.empty() && line.back() == '\r') line.pop_back();
  const char* expected_prefix = opt_.use_tcp ? "tcp://" : "/dev/";
  if (failure.empty() && line.rfind(expected_prefix, 0) != 0)
    failure = fmt::format("its first stdout line is not a {}: \"{}\"", opt_.use_tcp ? "tcp:// address" : "pty path", line);
  std::optional<ParsedPort> address;
  if (failure.empty() && opt_.use_tcp) {
    // the address as a --port string: one parser for what the emulator prints and users type
    auto parsed = parse_port(line);
    if (parsed && parsed->kind == PortKind::tcp) address = *parsed;
    else failure = fmt::format("its first stdout line is not a tcp:// address rig can use: \"{}\"", line);
  }
  if (!failure.empty()) {
    stop_child();
    const std::string said = one_line(held_stderr_);
    std::string status = exit_status_ ? fmt::format(" (exit status {})", *exit_status_) : "";
    return unexpected(make_error(ErrorKind::spawn, fmt::format("emulator {}: {}{}{}", exe_, failure, status,
                                                               said.empty() ? "" : "; it said: " + said)));
  }
  pty_path_ = line;
  stderr_->pass_through();

  drain_ = std::make_unique<Drain>();
  const int fd = stdout_fd_;
  drain_->thread = std::thread([fd] {
    char buf[512];
    for (;;) {
      const ssize_t n = ::read(fd, buf, sizeof buf);
      if (n > 0) continue;
      if (n < 0 && errno == EINTR) continue;
      return;
    }
  });

  if (address) {
    tty_ = std::make_unique<TcpTransport>(address->path, address->tcp_port, opt_.start_timeout_ms);
  } else {
    tty_ = std::make_unique<TtyTransport>(pty_path_);
  }
  if (auto rc = tty_->open(); !rc) {
    const Error e = rc.error();
    stop_child();
    return unexpected(make_error(e.kind, fmt::format("emulator {}: {}", exe_, e.message)));
  }
  return {};
}

void EmulatorTransport::stop_child() noexcept {
  if (tty_) tty_->close();
  if (pid_ > 0) {
    ::kill(pid_, SIGTERM);
    const auto deadline = Clock::now() + std::chrono::milliseconds(opt_.terminate_grace_ms);
    int status = 0;
    pid_t r = 0;
    for (;;) {
      r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_ || (r < 0 && errno != EINTR)) break;
      if (Clock::now() >= deadline) {
        ::kill(pid_, SIGKILL);
        do {
          r = ::waitpid(pid_, &status, 0);
        } while (r < 0 && errno == EINTR);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (r == pid_) exit_status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    pid_ = -1;
  }
  // The child is gone, so its ends of the pipes are closed and the drain threads see EOF.
  if (drain_ && drain_->thread.joinable()) drain_->thread.join();
  drain_.reset();
  if (stderr_) held_stderr_ = stderr_->finish();
  stderr_.reset();
  if (stdout_fd_ >= 0) ::close(stdout_fd_);
  stdout_fd_ = -1;
}

void EmulatorTransport::close() noexcept { stop_child(); }

bool EmulatorTransport::is_open() const noexcept { return pid_ > 0 && tty_ && tty_->is_open(); }

IoResult EmulatorTransport::write(std::span<const std::uint8_t> bytes, int timeout_ms) {
  if (!tty_) return IoResult::error("emulator not started");
  return tty_->write(bytes, timeout_ms);
}

IoResult EmulatorTransport::read(std::span<std::uint8_t> buffer, int timeout_ms) {
  if (!tty_) return IoResult::error("emulator not started");
  return tty_->read(buffer, timeout_ms);
}

std::string EmulatorTransport::describe() const {
  std::string args;
  for (const auto& a : opt_.args) args += " " + a;
  return fmt::format("emulator {}{} (pid {}, {})", exe_.empty() ? "vc33-emu" : exe_, args, pid_,
                     pty_path_.empty() ? "no pty" : pty_path_);
}

}  // namespace drivers
