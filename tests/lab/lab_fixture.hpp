// A board exported the way a lab exports one: the real vc33-emu on a pty (paced like a UART
// with --baud), and Debian's real ser2net serving that pty on 127.0.0.1, raw or
// telnet(rfc2217), on a free port the kernel picks at run time (port 0; the port is read back
// from /proc). Used by the ser2net tests and by lab_export (the labgrid example's driver).
//
// Nothing outlives the test: each child runs in its own process group with
// PR_SET_PDEATHSIG(SIGKILL) (the kernel kills it if the test process dies, even by SIGKILL or a
// crash), and the destructors (so also stack unwinding) SIGTERM the group, wait, SIGKILL, reap.
#pragma once

#include <dirent.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace lab_test {

using Clock = std::chrono::steady_clock;

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// A spawned program. With capture_stdout, stdout is captured line by line (a thread drains it,
// so a chatty child never blocks) and stderr goes to `log_path`; without, both go to `log_path`
// (written synchronously by the child: what it logged before an action is in the file after it).
class Child {
 public:
  Child(const std::vector<std::string>& argv, const std::string& log_path, bool capture_stdout = true) {
    std::vector<std::string> args = argv;
    std::vector<char*> cargv;
    for (auto& a : args) cargv.push_back(a.data());
    cargv.push_back(nullptr);
    int out[2] = {-1, -1};
    if (capture_stdout && ::pipe2(out, O_CLOEXEC) != 0) throw std::runtime_error("pipe2 failed");
    const int log_fd = log_path.empty() ? -1 : ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    const pid_t parent = ::getpid();
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      ::setpgid(0, 0);                       // its own group: stop() reaches anything it forks
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);    // the test died: so does the child
      if (::getppid() != parent) ::_exit(127);  // it died before prctl took effect
      if (capture_stdout) ::dup2(out[1], STDOUT_FILENO);
      else if (log_fd >= 0) ::dup2(log_fd, STDOUT_FILENO);
      if (log_fd >= 0) ::dup2(log_fd, STDERR_FILENO);
      ::execvp(cargv[0], cargv.data());
      ::_exit(127);
    }
    ::setpgid(pid_, pid_);  // also from here, so stop() never races the child's own setpgid
    if (log_fd >= 0) ::close(log_fd);
    if (!capture_stdout) {
      eof_ = true;
      return;
    }
    ::close(out[1]);
    out_fd_ = out[0];
    drain_ = std::thread([this] {
      char buf[512];
      for (;;) {
        const ssize_t n = ::read(out_fd_, buf, sizeof buf);
        if (n < 0 && errno == EINTR) continue;
        std::lock_guard lk(m_);
        if (n <= 0) {
          eof_ = true;
          cv_.notify_all();
          return;
        }
        out_.append(buf, static_cast<std::size_t>(n));
        cv_.notify_all();
      }
    });
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child() { stop(); }

  pid_t pid() const { return pid_; }

  // The first stdout line, or nullopt if none within the timeout (or the child exited first).
  std::optional<std::string> first_line(int timeout_ms) {
    std::unique_lock lk(m_);
    cv_.wait_for(lk, std::chrono::milliseconds(timeout_ms), [&] { return eof_ || out_.find('\n') != std::string::npos; });
    const auto nl = out_.find('\n');
    if (nl == std::string::npos) return std::nullopt;
    return out_.substr(0, nl);
  }
  std::string output() {
    std::lock_guard lk(m_);
    return out_;
  }

  // Still running? (Reaps it if it has exited, keeping the status.)
  bool running() {
    if (pid_ <= 0) return false;
    int st = 0;
    const pid_t r = ::waitpid(pid_, &st, WNOHANG);
    if (r == pid_) {
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      pid_ = -1;
      return false;
    }
    return true;
  }

  // Waits up to timeout_ms for the child to exit by itself; its status, or nullopt.
  std::optional<int> wait(int timeout_ms) {
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    while (running()) {
      if (Clock::now() >= deadline) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));  // no SIGCHLD plumbing in a test helper
    }
    return status_;
  }

  // SIGTERM to the group, up to grace_ms, then SIGKILL; reaps. Returns the exit status
  // (128 + signal when killed), or the status it already had.
  int stop(int grace_ms = 2000) {
    if (pid_ > 0) {
      ::kill(-pid_, SIGTERM);
      const auto deadline = Clock::now() + std::chrono::milliseconds(grace_ms);
      int st = 0;
      for (;;) {
        const pid_t r = ::waitpid(pid_, &st, WNOHANG);
        if (r == pid_ || (r < 0 && errno != EINTR)) break;
        if (Clock::now() >= deadline) {
          ::kill(-pid_, SIGKILL);
          while (::waitpid(pid_, &st, 0) < 0 && errno == EINTR) {
          }
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(2));  // no event for "a child exited" without SIGCHLD plumbing
      }
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      pid_ = -1;
    }
    if (drain_.joinable()) drain_.join();
    if (out_fd_ >= 0) ::close(out_fd_);
    out_fd_ = -1;
    return status_;
  }

 private:
  pid_t pid_ = -1;
  int out_fd_ = -1;
  int status_ = -1;
  std::thread drain_;
  std::mutex m_;
  std::condition_variable cv_;
  std::string out_;
  bool eof_ = false;
};

inline std::string find_ser2net() {
  for (const char* p : {"/usr/sbin/ser2net", "/usr/bin/ser2net", "/usr/local/sbin/ser2net"})
    if (::access(p, X_OK) == 0) return p;
  return {};
}

struct Listening {
  std::string address;  // as /proc/net/tcp writes it: 0100007F is 127.0.0.1
  int port = 0;
  bool loopback() const { return address == "0100007F" || address == "00000000000000000000000001000000"; }
};

// TCP sockets a process listens on, from /proc/PID/fd (socket inodes) and /proc/PID/net/tcp{,6}.
inline std::vector<Listening> listening_ports(pid_t pid) {
  std::set<std::string> inodes;
  const std::string fd_dir = "/proc/" + std::to_string(pid) + "/fd";
  if (DIR* d = ::opendir(fd_dir.c_str())) {
    while (dirent* e = ::readdir(d)) {
      char target[128] = {};
      const std::string link = fd_dir + "/" + e->d_name;
      const ssize_t n = ::readlink(link.c_str(), target, sizeof target - 1);
      if (n > 9 && std::strncmp(target, "socket:[", 8) == 0) inodes.insert(std::string(target + 8, static_cast<std::size_t>(n) - 9));
    }
    ::closedir(d);
  }
  std::vector<Listening> ports;
  for (const char* table : {"/net/tcp", "/net/tcp6"}) {
    std::ifstream f("/proc/" + std::to_string(pid) + table);
    std::string line;
    std::getline(f, line);  // header
    while (std::getline(f, line)) {
      std::istringstream in(line);
      std::string sl, local, remote, st, queues, timer, retr, uid, timeout, inode;
      in >> sl >> local >> remote >> st >> queues >> timer >> retr >> uid >> timeout >> inode;
      if (st == "0A" && inodes.count(inode))
        ports.push_back({local.substr(0, local.find(':')), std::stoi(local.substr(local.find(':') + 1), nullptr, 16)});
    }
  }
  return ports;
}

enum class Protocol { raw, rfc2217 };

struct ExportOptions {
  std::string emulator;            // vc33-emu executable
  std::string dir;                 // where the configuration and logs go (exists)
  Protocol protocol = Protocol::rfc2217;
  unsigned baud = 2'000'000;       // the emulator's UART pacing and ser2net's line setting
  std::vector<std::string> emulator_args;
  int start_timeout_ms = 10000;
  // A ser2net.yaml to use instead of the generated one (e.g. lab/labgrid/ser2net.yaml): its
  // first connection is pointed at this export - the accepter at 127.0.0.1 port 0, the
  // serialdev connector at the emulator's pty and `baud`; everything else is kept as written.
  std::string config_template;
};

inline std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  int depth = 0;  // commas inside "telnet(rfc2217,...)" options are not separators
  for (const char c : s) {
    if (c == '(') ++depth;
    if (c == ')') --depth;
    if (c == ',' && depth == 0) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

inline std::string join_commas(const std::vector<std::string>& v) {
  std::string out;
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? "," : "") + v[i];
  return out;
}

// The template's first accepter and connector, rewritten (see ExportOptions::config_template).
inline std::string retarget_ser2net_config(const std::string& yaml, const std::string& pty, unsigned baud) {
  std::istringstream in(yaml);
  std::ostringstream out;
  bool accepter_done = false, connector_done = false;
  for (std::string line; std::getline(in, line);) {
    const auto key = line.find_first_not_of(' ');
    auto value_of = [&](const char* name) -> std::optional<std::string> {
      const std::string k = std::string(name) + ":";
      if (key == std::string::npos || line.compare(key, k.size(), k) != 0) return std::nullopt;
      std::string v = line.substr(key + k.size());
      v.erase(0, v.find_first_not_of(' '));
      if (const auto hash = v.find(" #"); hash != std::string::npos) v.erase(hash);
      while (!v.empty() && v.back() == ' ') v.pop_back();
      return v;
    };
    if (auto v = value_of("accepter"); v && !accepter_done) {
      auto parts = split_commas(*v);
      std::size_t tcp = parts.size();
      for (std::size_t i = 0; i < parts.size(); ++i)
        if (parts[i].rfind("tcp", 0) == 0) tcp = i;
      if (tcp == parts.size()) throw std::runtime_error("ser2net template: no tcp in accepter: " + *v);
      parts.resize(tcp + 1);
      parts.push_back("127.0.0.1");
      parts.push_back("0");
      line = line.substr(0, key) + "accepter: " + join_commas(parts);
      accepter_done = true;
    } else if (auto c = value_of("connector"); c && !connector_done) {
      auto parts = split_commas(*c);
      if (parts.size() < 2 || parts[0] != "serialdev") throw std::runtime_error("ser2net template: not a serialdev connector: " + *c);
      parts[1] = pty;
      const std::string speed = std::to_string(baud) + "n81";
      if (parts.size() > 2 && !parts[2].empty() && std::isdigit(static_cast<unsigned char>(parts[2][0]))) parts[2] = speed;
      else parts.insert(parts.begin() + 2, speed);
      line = line.substr(0, key) + "connector: " + join_commas(parts);
      connector_done = true;
    }
    out << line << "\n";
  }
  if (!accepter_done || !connector_done) throw std::runtime_error("ser2net template: no accepter/connector found");
  return out.str();
}

// vc33-emu --pty exported by ser2net. Throws std::runtime_error with the logs when either
// program does not come up.
class Ser2netExport {
 public:
  explicit Ser2netExport(ExportOptions o) : opt_(std::move(o)) {
    const std::string ser2net = find_ser2net();
    if (ser2net.empty()) throw std::runtime_error("ser2net is not installed (scripts/setup.sh installs Debian's ser2net)");
    std::vector<std::string> emu{opt_.emulator, "--pty", "--baud", std::to_string(opt_.baud), "--log-level", "error"};
    emu.insert(emu.end(), opt_.emulator_args.begin(), opt_.emulator_args.end());
    emulator_ = std::make_unique<Child>(emu, opt_.dir + "/emulator.log");
    const auto line = emulator_->first_line(opt_.start_timeout_ms);
    if (!line || line->rfind("/dev/", 0) != 0)
      throw std::runtime_error("vc33-emu did not print its pty: " + emulator_->output() + slurp(opt_.dir + "/emulator.log"));
    pty_ = *line;

    // ser2net 4.x YAML (ser2net.yaml(5)): loopback only, port 0 = a free port chosen now;
    // tcp(nodelay): no Nagle on ser2net's side (with it a reply waits for our delayed ACK, ~40 ms
    // per round trip: the paper run took twice as long, see docs/link.md); "local" = ignore modem
    // control lines (a pty has none).
    config_ = opt_.dir + "/ser2net.yaml";
    if (!opt_.config_template.empty()) {
      const std::string yaml = retarget_ser2net_config(slurp(opt_.config_template), pty_, opt_.baud);
      const auto accepter = yaml.find("accepter:");
      opt_.protocol = yaml.substr(accepter, yaml.find('\n', accepter) - accepter).find("rfc2217") != std::string::npos
                          ? Protocol::rfc2217
                          : Protocol::raw;
      std::ofstream(config_) << yaml;
    } else
      std::ofstream(config_) << "%YAML 1.1\n---\n"
                           << "connection: &board\n"
                           << "  accepter: " << (opt_.protocol == Protocol::rfc2217 ? "telnet(rfc2217),tcp(nodelay)" : "tcp(nodelay)")
                           << ",127.0.0.1,0\n"
                           << "  connector: serialdev," << pty_ << "," << opt_.baud << "n81,local\n"
                           << "  options:\n"
                           << "    kickolduser: false\n";
    // -d: stay in the foreground, log to stdout; -u: no UUCP lock files (a pty needs none and
    // /var/lock may not be writable).
    ser2net_log_ = opt_.dir + "/ser2net.log";
    ser2net_ = std::make_unique<Child>(std::vector<std::string>{ser2net, "-d", "-u", "-c", config_}, ser2net_log_,
                                       /*capture_stdout=*/false);
    const auto deadline = Clock::now() + std::chrono::milliseconds(opt_.start_timeout_ms);
    for (;;) {
      if (const auto ports = listening_ports(ser2net_->pid()); !ports.empty()) {
        for (const auto& l : ports)
          if (!l.loopback())
            throw std::runtime_error("ser2net listens beyond loopback (address " + l.address + "):\n" + slurp(config_));
        port_ = ports.front().port;
        break;
      }
      if (!ser2net_->running())
        throw std::runtime_error("ser2net exited at start: " + slurp(ser2net_log_) + "\nconfiguration:\n" + slurp(config_));
      if (Clock::now() > deadline)
        throw std::runtime_error("ser2net is not listening after " + std::to_string(opt_.start_timeout_ms) +
                                 " ms: " + slurp(ser2net_log_));
      std::this_thread::sleep_for(std::chrono::milliseconds(2));  // /proc has no event for "listening"
    }
    // ser2net logs a bad configuration item ("FILE:LINE(column N): Unknown config item") and
    // carries on without it: a configuration it did not fully take is an error here.
    if (const std::string log = slurp(ser2net_log_); log.find(config_ + ":") != std::string::npos)
      throw std::runtime_error("ser2net did not accept its configuration:\n" + log + "\nconfiguration:\n" + slurp(config_));
  }

  int port() const { return port_; }
  Protocol protocol() const { return opt_.protocol; }
  const std::string& pty() const { return pty_; }
  // The rig's --port for this export.
  std::string url() const {
    return opt_.protocol == Protocol::rfc2217
               ? "rfc2217://127.0.0.1:" + std::to_string(port_) + "?baud=" + std::to_string(opt_.baud)
               : "tcp://127.0.0.1:" + std::to_string(port_);
  }
  std::string ser2net_log() { return slurp(ser2net_log_); }
  std::string emulator_log() { return slurp(opt_.dir + "/emulator.log"); }
  pid_t ser2net_pid() const { return ser2net_ ? ser2net_->pid() : -1; }
  pid_t emulator_pid() const { return emulator_ ? emulator_->pid() : -1; }
  bool emulator_running() { return emulator_ && emulator_->running(); }

  // ser2net first (it holds the pty open), then the emulator. Returns the emulator's status.
  int stop() {
    if (ser2net_) ser2net_->stop();
    return emulator_ ? emulator_->stop() : -1;
  }

 private:
  ExportOptions opt_;
  std::string pty_, config_, ser2net_log_;
  int port_ = 0;
  // Destroyed in reverse order: ser2net before the emulator.
  std::unique_ptr<Child> emulator_;
  std::unique_ptr<Child> ser2net_;
};

}  // namespace lab_test
