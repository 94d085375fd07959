// The host end of vc33-emu for tests: the emulator process (path VC33_EMU_PATH), a pty/TCP link
// with the real wire codec, message helpers, the paper configuration and a deterministic record.
// Shared by the emulator test files (test_emulator.cpp, test_defects.cpp); the messages themselves
// are in emu_messages.hpp.
#pragma once

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "emu_messages.hpp"

namespace emu_test {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

inline constexpr auto kReplyTimeout = 5s;  // generous: ASan builds on a loaded 2-core machine

// ---- the emulator process ----

// Forks and execs vc33-emu with `args`; in the child, `out` becomes its stdout and `err`, if >= 0,
// its stderr. It gets PR_SET_PDEATHSIG, so it never outlives a crashed test.
inline pid_t spawn_emulator(const std::vector<std::string>& args, int out, int err) {
  std::vector<std::string> argv_s{VC33_EMU_PATH};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork");
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    ::dup2(out, STDOUT_FILENO);
    if (err >= 0) ::dup2(err, STDERR_FILENO);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

class Emulator {
 public:
  explicit Emulator(const std::vector<std::string>& args) {
    int out[2];
    if (::pipe2(out, O_CLOEXEC) != 0) throw std::runtime_error("pipe2");
    pid_ = spawn_emulator(args, out[1], -1);
    ::close(out[1]);
    stdout_fd_ = out[0];
    address_ = read_line(10s);
  }
  Emulator(const Emulator&) = delete;
  Emulator& operator=(const Emulator&) = delete;
  ~Emulator() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (stdout_fd_ >= 0) ::close(stdout_fd_);
  }

  const std::string& address() const { return address_; }

  // Waits for the process to end; its wait status, or nullopt after `limit` (still running).
  std::optional<int> wait_exit(std::chrono::milliseconds limit) {
    const auto deadline = Clock::now() + limit;
    for (;;) {
      int status = 0;
      const pid_t r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        return status;
      }
      if (Clock::now() >= deadline) return std::nullopt;
      ::usleep(2000);
    }
  }
  void signal(int signo) { ::kill(pid_, signo); }

 private:
  std::string read_line(std::chrono::milliseconds limit) {
    std::string line;
    const auto deadline = Clock::now() + limit;
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() <= 0) throw std::runtime_error("vc33-emu printed no address line");
      pollfd p{stdout_fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
      char c = 0;
      if (::read(stdout_fd_, &c, 1) != 1) throw std::runtime_error("vc33-emu closed stdout");
      if (c == '\n') return line;
      line += c;
    }
  }

  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  std::string address_;
};

// ---- the host end of the line ----

class Link {
 public:
  static Link open_pty(const std::string& path) {
    const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (fd < 0) throw std::runtime_error("open " + path + ": " + std::strerror(errno));
    termios tio{};
    ::tcgetattr(fd, &tio);
    ::cfmakeraw(&tio);
    ::tcsetattr(fd, TCSANOW, &tio);
    return Link(fd);
  }
  static Link connect_tcp(const std::string& address) {
    // tcp://127.0.0.1:PORT
    const auto colon = address.rfind(':');
    const int port = std::stoi(address.substr(colon + 1));
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in sa{};
    sa.sin_family = AF_INET;
    sa.sin_port = htons(static_cast<std::uint16_t>(port));
    sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&sa), sizeof sa) != 0) {
      ::close(fd);
      throw std::runtime_error("connect " + address);
    }
    return Link(fd);
  }
  // tcp://HOST:PORT with any host getaddrinfo knows, an IPv6 one in brackets (tcp://[::1]:PORT).
  static Link connect_address(const std::string& address) {
    if (address.rfind("tcp://", 0) != 0) throw std::runtime_error("not a tcp:// address: " + address);
    std::string host = address.substr(6, address.rfind(':') - 6);
    const std::string port = address.substr(address.rfind(':') + 1);
    if (host.size() > 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
    addrinfo hints{};
    hints.ai_socktype = SOCK_STREAM;
    addrinfo* found = nullptr;
    if (::getaddrinfo(host.c_str(), port.c_str(), &hints, &found) != 0 || !found)
      throw std::runtime_error("cannot resolve " + address);
    const int fd = ::socket(found->ai_family, SOCK_STREAM | SOCK_CLOEXEC, 0);
    const int rc = fd < 0 ? -1 : ::connect(fd, found->ai_addr, found->ai_addrlen);
    ::freeaddrinfo(found);
    if (rc != 0) {
      if (fd >= 0) ::close(fd);
      throw std::runtime_error("connect " + address);
    }
    return Link(fd);
  }
  Link(Link&& o) noexcept : fd_(o.fd_), dec_(o.dec_), pending_(std::move(o.pending_)), at_(o.at_) { o.fd_ = -1; }
  Link(const Link&) = delete;
  ~Link() {
    if (fd_ >= 0) ::close(fd_);
  }

  void send_raw(const Bytes& bytes) {
    std::size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
      if (n < 0) throw std::runtime_error(std::string("write: ") + std::strerror(errno));
      done += static_cast<std::size_t>(n);
    }
  }
  static Bytes encode(const wire_frame& f) { return encode_frame(f); }
  void send(const wire_frame& f) { send_raw(encode(f)); }

  // Next well-formed frame from the board, or nullopt after the timeout.
  std::optional<wire_frame> recv(std::chrono::milliseconds timeout = kReplyTimeout) {
    const auto deadline = Clock::now() + timeout;
    for (;;) {
      while (at_ < pending_.size()) {
        const int rc = wire_decoder_push(&dec_, pending_[at_++], &frame_);
        if (rc == WIRE_OK) return frame_;
      }
      pending_.clear();
      at_ = 0;
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() <= 0) return std::nullopt;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
      std::uint8_t buf[65536];
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n <= 0) return std::nullopt;
      bytes_read_ += static_cast<std::size_t>(n);
      pending_.assign(buf, buf + n);
    }
  }
  std::size_t bytes_read() const { return bytes_read_; }
  const wire_decoder& decoder() const { return dec_; }

 private:
  explicit Link(int fd) : fd_(fd) { wire_decoder_init(&dec_); }
  int fd_;
  wire_decoder dec_{};
  wire_frame frame_{};
  Bytes pending_;
  std::size_t at_ = 0;
  std::size_t bytes_read_ = 0;
};

// Runs vc33-emu with `args` to its end: exit code and what it wrote on stderr (stdout discarded).
struct EmulatorRun {
  int exit_code = -1;
  std::string err;
};
inline EmulatorRun run_emulator(const std::vector<std::string>& args) {
  int err[2];
  if (::pipe2(err, O_CLOEXEC) != 0) throw std::runtime_error("pipe2");
  const int devnull = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
  const pid_t pid = spawn_emulator(args, devnull, err[1]);
  ::close(devnull);
  ::close(err[1]);
  EmulatorRun r;
  char buf[1024];
  for (ssize_t n; (n = ::read(err[0], buf, sizeof buf)) > 0;) r.err.append(buf, static_cast<std::size_t>(n));
  ::close(err[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

// ---- replies ----

template <class Msg, class Unpack>
Msg expect_reply(Link& link, unsigned type, unsigned seq, Unpack unpack) {
  const auto f = link.recv();
  Msg m{};
  EXPECT_TRUE(f.has_value()) << "no reply of type " << type << " seq " << seq;
  if (!f) return m;
  EXPECT_EQ(f->type, type);
  EXPECT_EQ(f->seq, seq);
  if (f->type == type) {
    EXPECT_EQ(unpack(&*f, &m), WIRE_OK);
  }
  return m;
}
inline wire_hello expect_hello(Link& l, unsigned seq) { return expect_reply<wire_hello>(l, WIRE_HELLO, seq, wire_unpack_hello); }
inline wire_ack expect_ack(Link& l, unsigned seq) { return expect_reply<wire_ack>(l, WIRE_ACK, seq, wire_unpack_ack); }
inline wire_nak expect_nak(Link& l, unsigned seq) { return expect_reply<wire_nak>(l, WIRE_NAK, seq, wire_unpack_nak); }
inline wire_error expect_error(Link& l, unsigned seq) { return expect_reply<wire_error>(l, WIRE_ERROR, seq, wire_unpack_error); }
inline wire_status expect_status(Link& l, unsigned seq) { return expect_reply<wire_status>(l, WIRE_STATUS, seq, wire_unpack_status); }
inline wire_filtered expect_filtered(Link& l, unsigned seq) {
  return expect_reply<wire_filtered>(l, WIRE_FILTERED, seq, wire_unpack_filtered);
}

// Emulator on a pty, boot HELLO consumed.
struct PtyBoard {
  Emulator emu;
  Link link;
  wire_hello boot{};
  explicit PtyBoard(std::vector<std::string> args)
      : emu([&] {
          args.insert(args.begin(), {"--pty", "--log-level", "warn"});
          return args;
        }()),
        link(Link::open_pty(emu.address())) {
    boot = expect_hello(link, 0);
  }
  void configure(unsigned seq, const wire_configure& c = paper_config()) {
    link.send(configure_frame(seq, c));
    EXPECT_EQ(expect_ack(link, seq).acked_type, WIRE_CONFIGURE);
  }
};

}  // namespace emu_test
