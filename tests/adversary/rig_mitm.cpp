// rig-mitm: a man in the middle between the rig and a real vc33-emu, for tests only
// (docs/emulator.md section 10). Invoked as the rig's emulator:
//
//   RIG_MITM_EMULATOR=build/bin/vc33-emu rig run SET --emulator build/bin/rig-mitm
//       --port 'emulator:--mutant NAME[:PARAM]'   (one command)
//
// It removes `--pty` and `--mutant NAME[:PARAM]` from its arguments, spawns the real emulator
// ($RIG_MITM_EMULATOR) with `--pty` and the rest, opens that emulator's pty, creates a pty of its
// own, prints its slave path as the first stdout line (as vc33-emu does) and relays both ways,
// frame by frame (docs/protocol.md section 3: COBS, one 0x00 per frame). A frame the mutant leaves
// alone, idle 0x00 and broken frames go through byte for byte; a frame it changes is re-encoded
// with the wire codec (a correct CRC), so the rig sees a well-formed lie.
//
// Lifetime: dies with its parent (PR_SET_PDEATHSIG), the emulator dies with it (PR_SET_PDEATHSIG
// in the child, SIGTERM then SIGKILL at exit); on SIGTERM/SIGINT it exits 0, when the emulator
// exits it flushes what the board sent (up to 2 s for the host to read it) and exits with the
// emulator's code. Every wait is bounded. Exit 2: bad usage or the emulator did not start.
// On exit it writes one line to stderr: `rig-mitm: MUTANT changed N frames`.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "c3x_float.h"
#include "hostio/pty.hpp"
#include "wire.h"

namespace {

using Bytes = std::vector<std::uint8_t>;
using Clock = std::chrono::steady_clock;

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr, "rig-mitm: %s\n", why.c_str());
  std::exit(2);
}

constexpr std::uint32_t kC3xZero = 0x80000000u;  // C3x 0.0
constexpr std::uint32_t kC3xOne = 0x00000000u;   // C3x 1.0

std::uint32_t ulp(std::uint32_t word) { return word ^ 1u; }  // one unit of the fraction's last place

// The adversaries: what each changes (docs/emulator.md section 10 has the table).
enum class Kind {
  clean,
  ulp_late, swap_adjacent, hold, index_wrap,
  hello_ieee32, hello_double, hello_board_id, hello_fw_old,
  cycles_zero, cycles_third, clock_x100, clock_div100,
  reboot_at_end, status_fault_noflags, status_unconfigured, status_next_off_by_one, status_boot_plus_one,
  hide_faults, hide_error_numeric, invent_fault, invent_error_numeric,
  cfg_trend1_zero, cfg_trend2_zero, cfg_bias_zero, cfg_p0_one, cfg_theta_zero, cfg_dt_100hz, cfg_form_paper,
  cfg_gain_zero,
  detect_static, memorise,
};

struct Spec {
  const char* name;
  Kind kind;
  bool param;          // takes :PARAM
  const char* dflt;    // its default (or "" if required)
};

const Spec kSpecs[] = {
    {"clean", Kind::clean, false, ""},
    {"ulp-late", Kind::ulp_late, true, "20000"},
    {"swap-adjacent", Kind::swap_adjacent, true, "20000"},
    {"hold", Kind::hold, true, "20000"},
    {"index-wrap", Kind::index_wrap, true, "32768"},
    {"hello-ieee32", Kind::hello_ieee32, false, ""},
    {"hello-double", Kind::hello_double, false, ""},
    {"hello-board-id", Kind::hello_board_id, true, "2"},
    {"hello-fw-old", Kind::hello_fw_old, false, ""},
    {"cycles-zero", Kind::cycles_zero, false, ""},
    {"cycles-third", Kind::cycles_third, false, ""},
    {"clock-x100", Kind::clock_x100, false, ""},
    {"clock-div100", Kind::clock_div100, false, ""},
    {"reboot-at-end", Kind::reboot_at_end, false, ""},
    {"status-fault-noflags", Kind::status_fault_noflags, false, ""},
    {"status-unconfigured", Kind::status_unconfigured, false, ""},
    {"status-next-off-by-one", Kind::status_next_off_by_one, false, ""},
    {"status-boot-plus-one", Kind::status_boot_plus_one, false, ""},
    {"hide-faults", Kind::hide_faults, false, ""},
    {"hide-error-numeric", Kind::hide_error_numeric, false, ""},
    {"invent-fault", Kind::invent_fault, false, ""},
    {"invent-error-numeric", Kind::invent_error_numeric, true, "1000"},
    {"cfg-trend1-zero", Kind::cfg_trend1_zero, false, ""},
    {"cfg-trend2-zero", Kind::cfg_trend2_zero, false, ""},
    {"cfg-bias-zero", Kind::cfg_bias_zero, false, ""},
    {"cfg-p0-one", Kind::cfg_p0_one, false, ""},
    {"cfg-theta-zero", Kind::cfg_theta_zero, false, ""},
    {"cfg-dt-100hz", Kind::cfg_dt_100hz, false, ""},
    {"cfg-form-paper", Kind::cfg_form_paper, false, ""},
    {"cfg-gain-zero", Kind::cfg_gain_zero, false, ""},
    {"detect-static", Kind::detect_static, true, "5"},
    {"memorise", Kind::memorise, true, ""},
};

std::uint64_t parse_u64(const std::string& s, const std::string& what) {
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(s.c_str(), &end, 10);
  if (s.empty() || *end || errno) usage(what + ": expected a number, got '" + s + "'");
  return v;
}

std::string hex(const std::uint8_t* p, std::size_t n) {
  std::string s;
  char b[3];
  for (std::size_t i = 0; i < n; ++i) {
    std::snprintf(b, sizeof b, "%02x", p[i]);
    s += b;
  }
  return s;
}

// Where the mutant's frames go: to the host (the rig) or to the board (the emulator).
struct Sink {
  Bytes to_host, to_board;
  static void encode(const wire_frame& f, Bytes& out) {
    std::uint8_t buf[WIRE_MAX_ENCODED];
    const std::size_t n = wire_encode(&f, buf, sizeof buf);
    if (n == 0) throw std::runtime_error("wire_encode failed");
    out.insert(out.end(), buf, buf + n);
  }
  void host(const wire_frame& f) { encode(f, to_host); }
  void board(const wire_frame& f) { encode(f, to_board); }
};

class Mutant {
 public:
  Mutant(const Spec& spec, std::string param) : spec_(spec), param_(std::move(param)) {
    if (spec.param && !param_.empty() && spec.kind != Kind::memorise) {
      if (spec.kind == Kind::detect_static) {
        limit_ = std::strtod(param_.c_str(), nullptr);
        if (!(limit_ > 0)) usage(std::string(spec.name) + ": LIMIT must be > 0");
      } else {
        index_ = parse_u64(param_, spec.name);
      }
    }
    if (spec.kind == Kind::memorise && param_.empty()) usage("memorise needs :FILE");
  }

  const char* name() const { return spec_.name; }
  unsigned long changed() const { return changed_; }

  // A frame from the host (the rig). Returns false to forward its bytes unchanged.
  bool from_host(wire_frame& f, Sink& sink) {
    switch (f.type) {
      case WIRE_SAMPLES: {
        seen_samples_ = true;
        wire_samples s;
        if (wire_unpack_samples(&f, &s) == WIRE_OK && spec_.kind == Kind::detect_static)
          for (unsigned i = 0; i < s.count; ++i) remember(inputs_, s.first_index + i, s.words[i]);
        return false;
      }
      case WIRE_STATUS:
        if (seen_samples_ && spec_.kind == Kind::reboot_at_end && hello_) {
          // As a reboot after the last reply: idle 0x00, then the unsolicited HELLO, seq 0.
          wire_hello h = *hello_;
          h.boot_count += 1;
          wire_frame out{};
          out.version = WIRE_PROTOCOL_VERSION;
          out.seq = 0;
          wire_pack_hello(&out, &h);
          sink.to_host.push_back(0);
          sink.host(out);
          ++changed_;
        }
        return false;
      case WIRE_CONFIGURE:
        return configure(f, sink);
      default:
        return false;
    }
  }

  // A frame from the board. Returns false to forward its bytes unchanged.
  bool from_board(wire_frame& f, Sink& sink) {
    switch (f.type) {
      case WIRE_HELLO: return hello(f, sink);
      case WIRE_FILTERED: return filtered(f, sink);
      case WIRE_STATUS: return status(f, sink);
      case WIRE_ERROR: {
        wire_error e;
        if (wire_unpack_error(&f, &e) != WIRE_OK || e.code != WIRE_ERR_NUMERIC) return false;
        if (spec_.kind == Kind::hide_faults || spec_.kind == Kind::hide_error_numeric) {
          ++changed_;
          return true;  // dropped
        }
        return false;
      }
      default: return false;
    }
  }

 private:
  static void remember(std::vector<std::uint32_t>& v, std::uint32_t index, std::uint32_t word) {
    if (index >= (1u << 24)) return;  // beyond any scenario of the set
    if (v.size() <= index) v.resize(index + 1, kC3xZero);
    v[index] = word;
  }

  bool hello(wire_frame& f, Sink& sink) {
    orig_ = f;
    wire_hello h;
    if (wire_unpack_hello(&f, &h) != WIRE_OK) return false;
    hello_ = h;  // the truth, for reboot-at-end
    switch (spec_.kind) {
      case Kind::hello_ieee32: h.float_format = WIRE_FLOAT_IEEE32; break;
      case Kind::hello_double: h.float_format = WIRE_FLOAT_DOUBLE; break;
      case Kind::hello_board_id: h.board_id = static_cast<dsp_u32>(index_); break;
      case Kind::hello_fw_old: h.fw_version = (0u << 16) | 9u; break;  // 0.9
      case Kind::clock_x100: h.cpu_hz = h.cpu_hz > 0xFFFFFFFFu / 100u ? 0xFFFFFFFFu : h.cpu_hz * 100u; break;
      case Kind::clock_div100: h.cpu_hz /= 100u; break;
      default: return false;
    }
    return repack(f, sink, wire_pack_hello(&f, &h));
  }

  bool filtered(wire_frame& f, Sink& sink) {
    orig_ = f;
    wire_filtered m;
    if (wire_unpack_filtered(&f, &m) != WIRE_OK) return false;
    const std::uint32_t first = m.first_index;
    const unsigned n = m.count;
    auto has = [&](std::uint64_t k) { return k >= first && k < std::uint64_t(first) + n; };
    bool touched = false;
    if (spec_.kind == Kind::hold) remember(outputs_, first + n - 1, m.words[n - 1]);
    switch (spec_.kind) {
      case Kind::ulp_late:
        if (has(index_)) m.words[index_ - first] = ulp(m.words[index_ - first]), touched = true;
        break;
      case Kind::swap_adjacent:
        // out[K] and out[K+1] exchanged, both in this frame (a K at the frame's end swaps K-1, K).
        if (has(index_) && n >= 2) {
          unsigned i = static_cast<unsigned>(index_ - first);
          if (i + 1 >= n) --i;
          std::swap(m.words[i], m.words[i + 1]);
          touched = true;
        }
        break;
      case Kind::hold:
        // out[K] = out[K-1] (the previous frame's last word when K starts a frame).
        if (has(index_) && index_ > 0) {
          const unsigned i = static_cast<unsigned>(index_ - first);
          if (i > 0) m.words[i] = m.words[i - 1];
          else if (index_ - 1 < outputs_.size()) m.words[0] = outputs_[index_ - 1];
          touched = true;
        }
        break;
      case Kind::index_wrap:
        for (unsigned i = 0; i < n; ++i)
          if (std::uint64_t(first) + i >= index_) m.words[i] = ulp(m.words[i]), touched = true;
        break;
      case Kind::cycles_zero: m.cycles = 0, touched = true; break;
      case Kind::cycles_third: m.cycles /= 3u, touched = true; break;
      case Kind::detect_static:
        for (unsigned i = 0; i < n; ++i) {
          const std::uint32_t k = first + i;
          if (k < inputs_.size() && std::fabs(c3x_to_double(inputs_[k])) < limit_) m.words[i] = ulp(m.words[i]), touched = true;
        }
        break;
      case Kind::memorise:
        if (!known_configuration_)
          for (unsigned i = 0; i < n; ++i) m.words[i] = ulp(m.words[i]), touched = true;
        break;
      default: break;
    }
    if (touched) touched = repack(f, sink, wire_pack_filtered(&f, &m));
    if (spec_.kind == Kind::invent_error_numeric && !invented_ && has(index_)) {
      // The FILTERED, then an ERROR NUMERIC with the same seq, as a board that latched overflow.
      if (!touched) sink.host(f);
      wire_frame e{};
      e.version = WIRE_PROTOCOL_VERSION;
      e.seq = f.seq;
      const wire_error err{WIRE_ERR_NUMERIC, 1u};
      wire_pack_error(&e, &err);
      sink.host(e);
      invented_ = true;
      ++changed_;
      return true;
    }
    return touched;
  }

  bool status(wire_frame& f, Sink& sink) {
    orig_ = f;
    wire_status s;
    if (wire_unpack_status(&f, &s) != WIRE_OK || !seen_samples_) return false;
    switch (spec_.kind) {  // the STATUS after the stream
      case Kind::reboot_at_end:
        if (!hello_) return false;
        s.state = WIRE_STATE_UNCONFIGURED;
        s.next_index = 0;
        s.frames_ok = 1;  // this STATUS request
        s.crc_errors = 0;
        s.framing_errors = 0;
        s.fault_flags = 0;
        s.boot_count = hello_->boot_count + 1;
        break;
      case Kind::status_fault_noflags: s.state = WIRE_STATE_FAULT, s.fault_flags = 0; break;
      case Kind::status_unconfigured: s.state = WIRE_STATE_UNCONFIGURED, s.next_index = 0; break;
      case Kind::status_next_off_by_one: s.next_index += 1; break;
      case Kind::status_boot_plus_one: s.boot_count += 1; break;
      case Kind::hide_faults:
        s.fault_flags = 0;
        if (s.state == WIRE_STATE_FAULT) s.state = WIRE_STATE_READY;
        break;
      case Kind::invent_fault: s.fault_flags |= 1u, s.state = WIRE_STATE_FAULT; break;  // overflow
      default: return false;
    }
    return repack(f, sink, wire_pack_status(&f, &s));
  }

  bool configure(wire_frame& f, Sink& sink) {
    wire_configure c;
    if (wire_unpack_configure(&f, &c) != WIRE_OK) return false;
    if (spec_.kind == Kind::memorise) {
      // Honest only for a configuration seen before (in any earlier run: the file persists).
      const std::string line = hex(f.payload, f.len);
      std::set<std::string> seen;
      {
        std::ifstream in(param_);
        for (std::string l; std::getline(in, l);) seen.insert(l);
      }
      known_configuration_ = seen.count(line) > 0;
      if (!known_configuration_) std::ofstream(param_, std::ios::app) << line << '\n';
      return false;
    }
    const wire_configure was = c;
    switch (spec_.kind) {
      case Kind::cfg_trend1_zero: c.trend1_word = kC3xZero; break;
      case Kind::cfg_trend2_zero: c.trend2_word = kC3xZero; break;
      case Kind::cfg_bias_zero: c.bias_word = kC3xZero; break;
      case Kind::cfg_p0_one: c.p0_word = kC3xOne; break;
      case Kind::cfg_theta_zero: for (auto& w : c.theta_word) w = kC3xZero; break;
      case Kind::cfg_dt_100hz: c.dt_word = c3x_from_double(0.01); break;
      case Kind::cfg_form_paper: c.form = WIRE_FORM_PAPER; break;
      case Kind::cfg_gain_zero: for (auto& w : c.gain_word) w = kC3xZero; break;
      default: return false;
    }
    if (std::memcmp(&was, &c, sizeof c) == 0) return false;  // the field already had that value
    if (wire_pack_configure(&f, &c) != WIRE_OK) return false;
    sink.board(f);
    ++changed_;
    return true;
  }

  // Sends f re-encoded, unless packing failed or the lie changed nothing (then the original bytes go).
  bool repack(wire_frame& f, Sink& sink, int packed) {
    if (packed != WIRE_OK) return false;
    if (f.len == orig_.len && std::memcmp(f.payload, orig_.payload, f.len) == 0) return false;
    sink.host(f);
    ++changed_;
    return true;
  }

  Spec spec_;
  std::string param_;
  std::uint64_t index_ = 0;
  double limit_ = 5.0;
  unsigned long changed_ = 0;
  bool seen_samples_ = false, invented_ = false, known_configuration_ = false;
  std::optional<wire_hello> hello_;
  wire_frame orig_{};  // the board's frame before the lie
  std::vector<std::uint32_t> inputs_, outputs_;
};

// One direction: raw bytes in, whole frames out (each unchanged unless the mutant replaced it).
class Relay {
 public:
  explicit Relay(bool from_host) : from_host_(from_host) { wire_decoder_init(&dec_); }
  void push(const std::uint8_t* p, std::size_t n, Mutant& mutant, Sink& sink) {
    Bytes& pass = from_host_ ? sink.to_board : sink.to_host;
    for (std::size_t i = 0; i < n; ++i) {
      raw_.push_back(p[i]);
      const int r = wire_decoder_push(&dec_, p[i], &frame_);
      if (p[i] != 0) {
        if (raw_.size() > 2 * WIRE_MAX_ENCODED) {  // overlong garbage: pass it on as it came
          pass.insert(pass.end(), raw_.begin(), raw_.end());
          raw_.clear();
        }
        continue;
      }
      const bool replaced = r == WIRE_OK && (from_host_ ? mutant.from_host(frame_, sink) : mutant.from_board(frame_, sink));
      if (!replaced) pass.insert(pass.end(), raw_.begin(), raw_.end());
      raw_.clear();
    }
  }

 private:
  bool from_host_;
  wire_decoder dec_;
  wire_frame frame_{};
  Bytes raw_;
};

void set_nonblocking(int fd) { ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK); }

// Writes what it can of `q` to fd; false when the fd is gone.
bool flush_some(int fd, Bytes& q) {
  while (!q.empty()) {
    const ssize_t w = ::write(fd, q.data(), q.size());
    if (w > 0) {
      q.erase(q.begin(), q.begin() + w);
      continue;
    }
    if (w < 0 && errno == EINTR) continue;
    return w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK);
  }
  return true;
}

struct Child {
  pid_t pid = -1;
  std::optional<int> status;  // exit code or 128 + signal, once reaped
  bool reap(bool block) {
    if (pid < 0 || status) return status.has_value();
    int st = 0;
    const pid_t r = ::waitpid(pid, &st, block ? 0 : WNOHANG);
    if (r != pid) return false;
    status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    return true;
  }
  void stop() {
    if (pid < 0 || reap(false)) return;
    ::kill(pid, SIGTERM);
    const auto deadline = Clock::now() + std::chrono::seconds(1);
    while (Clock::now() < deadline)
      if (reap(false)) return;
      else ::usleep(5000);
    ::kill(pid, SIGKILL);
    reap(true);
  }
};

}  // namespace

int main(int argc, char** argv) {
  ::prctl(PR_SET_PDEATHSIG, SIGTERM);
  const pid_t parent = ::getppid();
  std::string mutant_text = "clean";
  std::vector<std::string> args;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--pty") continue;
    if (a == "--tcp") usage("serves on a pty only");
    if (a == "--mutant") {
      if (++i >= argc) usage("--mutant needs NAME[:PARAM]");
      mutant_text = argv[i];
      continue;
    }
    args.push_back(a);
  }
  const auto colon = mutant_text.find(':');
  const std::string name = mutant_text.substr(0, colon);
  const Spec* spec = nullptr;
  for (const auto& s : kSpecs)
    if (name == s.name) spec = &s;
  if (!spec) usage("unknown mutant '" + name + "'");
  if (colon != std::string::npos && !spec->param) usage("mutant '" + name + "' takes no parameter");
  Mutant mutant(*spec, colon != std::string::npos ? mutant_text.substr(colon + 1) : std::string(spec->dflt));

  const char* emulator = std::getenv("RIG_MITM_EMULATOR");
  if (!emulator || !*emulator) usage("RIG_MITM_EMULATOR (the real vc33-emu) is not set");

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  ::sigaction(SIGTERM, &sa, nullptr);
  ::sigaction(SIGINT, &sa, nullptr);
  ::signal(SIGPIPE, SIG_IGN);

  int out_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0) usage("pipe failed");
  Child child;
  child.pid = ::fork();
  if (child.pid < 0) usage("fork failed");
  if (child.pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    ::dup2(out_pipe[1], STDOUT_FILENO);
    std::vector<char*> av;
    av.push_back(const_cast<char*>(emulator));
    av.push_back(const_cast<char*>("--pty"));
    for (auto& a : args) av.push_back(a.data());
    av.push_back(nullptr);
    ::execv(emulator, av.data());
    std::fprintf(stderr, "rig-mitm: exec %s: %s\n", emulator, std::strerror(errno));
    ::_exit(127);
  }
  ::close(out_pipe[1]);

  // The emulator's first stdout line: its pty path (5 s at most).
  std::string path;
  {
    const auto deadline = Clock::now() + std::chrono::seconds(5);
    char c;
    while (true) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
      pollfd p{out_pipe[0], POLLIN, 0};
      if (left <= 0 || ::poll(&p, 1, static_cast<int>(left)) <= 0) {
        child.stop();
        usage("the emulator printed no pty path");
      }
      const ssize_t r = ::read(out_pipe[0], &c, 1);
      if (r <= 0) {
        child.reap(true);
        std::fprintf(stderr, "rig-mitm: the emulator exited (%d) before printing its pty path\n", child.status.value_or(-1));
        return 2;
      }
      if (c == '\n') break;
      path += c;
    }
    ::close(out_pipe[0]);
  }

  int board = -1;
  hostio::Pty own;
  try {
    board = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (board < 0) throw std::runtime_error("open " + path + ": " + std::strerror(errno));
    hostio::make_raw(board, std::nullopt, path);
    own = hostio::open_pty();
  } catch (const std::exception& e) {
    child.stop();
    usage(e.what());
  }
  set_nonblocking(board);
  set_nonblocking(own.master.get());
  std::printf("%s\n", own.slave_path.c_str());
  std::fflush(stdout);

  Sink sink;
  Relay up(true), down(false);
  bool board_gone = false;
  constexpr std::size_t kQueueLimit = 1u << 20;
  std::uint8_t buf[65536];
  while (!g_stop && !board_gone) {
    if (::getppid() != parent) break;
    pollfd p[2] = {{own.master.get(), 0, 0}, {board, 0, 0}};
    if (sink.to_board.size() < kQueueLimit) p[0].events |= POLLIN;
    if (!sink.to_host.empty()) p[0].events |= POLLOUT;
    if (sink.to_host.size() < kQueueLimit) p[1].events |= POLLIN;
    if (!sink.to_board.empty()) p[1].events |= POLLOUT;
    const int r = ::poll(p, 2, 50);
    if (r < 0 && errno != EINTR) break;
    if (r <= 0) {
      if (child.reap(false)) board_gone = true;
      continue;
    }
    try {
      if (p[0].revents & POLLIN) {
        const ssize_t n = ::read(own.master.get(), buf, sizeof buf);
        if (n > 0) up.push(buf, static_cast<std::size_t>(n), mutant, sink);
      }
      if (p[1].revents & POLLIN) {
        const ssize_t n = ::read(board, buf, sizeof buf);
        if (n > 0) down.push(buf, static_cast<std::size_t>(n), mutant, sink);
        else if (n == 0 || errno == EIO) board_gone = true;
      } else if (p[1].revents & (POLLHUP | POLLERR)) {
        board_gone = true;
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "rig-mitm: %s\n", e.what());
      break;
    }
    if (!flush_some(board, sink.to_board)) board_gone = true;
    flush_some(own.master.get(), sink.to_host);
  }
  if (board_gone && !g_stop) {
    // The board is gone: what it sent still reaches the host (2 s at most), then its exit code.
    const auto deadline = Clock::now() + std::chrono::seconds(2);
    while (!sink.to_host.empty() && Clock::now() < deadline && !g_stop) {
      pollfd p{own.master.get(), POLLOUT, 0};
      ::poll(&p, 1, 20);
      if (!flush_some(own.master.get(), sink.to_host)) break;
    }
    hostio::wait_drained(own.slave.get(), std::chrono::milliseconds(2000));
  }
  ::close(board);
  child.stop();
  std::fprintf(stderr, "rig-mitm: %s changed %lu frames\n", mutant.name(), mutant.changed());
  if (g_stop) return 0;
  return board_gone ? child.status.value_or(0) : 0;
}
