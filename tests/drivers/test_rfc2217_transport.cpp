// Rfc2217Transport over real loopback TCP against a scripted telnet peer, for what Debian's
// ser2net (tests/lab) cannot be made to do: refuse the Com Port option, set another baud rate,
// say nothing, send notifications, option requests and a SIGNATURE request in the middle of the
// data, suspend our output (FLOWCONTROL-SUSPEND/RESUME), and hang up mid-run. The peer decodes
// what the client sends with its own few lines (un-escaping IAC IAC, skipping commands), not
// with the codec under test. Port strings for tcp:// and rfc2217:// are checked here too.
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <future>
#include <thread>

#include <gtest/gtest.h>

#include "drivers/open_transport.hpp"
#include "drivers/rfc2217_transport.hpp"

using namespace drivers;
using namespace drivers::rfc2217::telnet;
using Bytes = std::vector<std::uint8_t>;
using Clock = std::chrono::steady_clock;

namespace {

// What a peer reads from the client, as the client meant it: data, and the commands apart.
struct ClientStream {
  Bytes raw;
  Bytes data() const {  // IAC IAC -> 0xFF; IAC verb option and IAC SB ... IAC SE dropped
    Bytes out;
    std::size_t i = 0;
    while (i < raw.size()) {
      const std::uint8_t b = raw[i++];
      if (b != IAC) {
        out.push_back(b);
        continue;
      }
      if (i >= raw.size()) break;
      const std::uint8_t c = raw[i++];
      if (c == IAC) {
        out.push_back(IAC);
      } else if (c >= WILL) {
        ++i;  // the option byte
      } else if (c == SB) {
        while (i + 1 < raw.size() && !(raw[i] == IAC && raw[i + 1] == SE)) i += raw[i] == IAC ? 2 : 1;
        i += 2;
      }
    }
    return out;
  }
  bool contains(const Bytes& seq) const { return std::search(raw.begin(), raw.end(), seq.begin(), seq.end()) != raw.end(); }
};

// One scripted connection on 127.0.0.1, run in its own thread.
class Peer {
 public:
  explicit Peer(std::function<void(Peer&)> script) : script_(std::move(script)) {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
    ::listen(listen_fd_, 1);
    socklen_t len = sizeof a;
    ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] {
      fd_ = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd_ < 0) return;
      int one = 1;
      ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      script_(*this);
      if (fd_ >= 0) ::close(fd_);
    });
  }
  ~Peer() {
    if (thread_.joinable()) thread_.join();
    ::close(listen_fd_);
  }
  std::string port() const { return std::to_string(port_); }

  void send(const Bytes& b) {
    for (std::size_t done = 0; done < b.size();) {
      const ssize_t n = ::send(fd_, b.data() + done, b.size() - done, MSG_NOSIGNAL);
      if (n <= 0) return;
      done += static_cast<std::size_t>(n);
    }
  }
  // Reads until pred(stream) holds or timeout; false on timeout or EOF.
  bool read_until(const std::function<bool(const ClientStream&)>& pred, int timeout_ms = 3000) {
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    while (!pred(in)) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
      if (left <= 0) return false;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left)) <= 0) continue;
      std::uint8_t buf[65536];
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) return false;
      in.raw.insert(in.raw.end(), buf, buf + n);
    }
    return true;
  }
  void hang_up() {
    ::close(fd_);
    fd_ = -1;
  }

  ClientStream in;

 private:
  std::function<void(Peer&)> script_;
  int listen_fd_ = -1, fd_ = -1, port_ = 0;
  std::thread thread_;
};

const Bytes kSetCommands115200 = {IAC, SB, 44, 1, 0x00, 0x01, 0xC2, 0x00, IAC, SE, IAC, SB, 44, 2, 8, IAC, SE,
                                  IAC, SB, 44, 3, 1, IAC, SE, IAC, SB, 44, 4, 1, IAC, SE};
const Bytes kReplies115200 = {IAC, SB, 44, 101, 0x00, 0x01, 0xC2, 0x00, IAC, SE, IAC, SB, 44, 102, 8, IAC, SE,
                              IAC, SB, 44, 103, 1, IAC, SE, IAC, SB, 44, 104, 1, IAC, SE};

// A well-behaved server's side of the opening, like ser2net's.
bool accept_negotiation(Peer& p, const Bytes& replies = kReplies115200) {
  if (!p.read_until([](const ClientStream& s) { return s.contains({IAC, WILL, 44}); })) return false;
  p.send({IAC, DO, 44, IAC, DO, 0, IAC, WILL, 0, IAC, DO, 3, IAC, WILL, 3});
  if (!p.read_until([](const ClientStream& s) { return s.contains(kSetCommands115200); })) return false;
  p.send(replies);
  return true;
}

Bytes pattern(std::size_t n) {
  Bytes b(n);
  for (std::size_t i = 0; i < n; ++i) b[i] = static_cast<std::uint8_t>(i * 37 + (i >> 8));  // every value, 0xFF often
  return b;
}

Bytes read_all(Transport& t, std::size_t n, int timeout_ms = 3000) {
  Bytes got;
  Bytes buf(4096);
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  while (got.size() < n && Clock::now() < deadline) {
    const IoResult r = t.read(buf, 100);
    if (r.status == IoStatus::data) got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(r.bytes));
    else if (r.status != IoStatus::timeout) break;
  }
  return got;
}

}  // namespace

TEST(Rfc2217Transport, OpensOnlyOnceEverySettingIsConfirmed) {
  Peer peer([](Peer& p) {
    ASSERT_TRUE(accept_negotiation(p));
    p.send({0x10, 0xFF, 0xFF, 0x11});  // data after the negotiation
    p.read_until([](const ClientStream& s) { return s.data().size() >= 3; });
  });
  Rfc2217Transport t("127.0.0.1", peer.port());
  auto rc = t.open();
  ASSERT_TRUE(rc) << rc.error().message;
  EXPECT_TRUE(t.binary_both_ways());
  EXPECT_EQ(t.server_state().baud, 115200u);
  EXPECT_EQ(read_all(t, 3), (Bytes{0x10, 0xFF, 0x11}));
  ASSERT_EQ(t.write(Bytes{0xFF, 0x00, 0xFF}, 1000).status, IoStatus::data);
}

TEST(Rfc2217Transport, ARefusedComPortOptionIsABadConfigError) {
  Peer peer([](Peer& p) {
    p.read_until([](const ClientStream& s) { return s.contains({IAC, WILL, 44}); });
    p.send({IAC, DONT, 44, IAC, DO, 0, IAC, WILL, 0});
    p.read_until([](const ClientStream&) { return false; }, 500);  // until the client hangs up
  });
  Rfc2217Transport t("127.0.0.1", peer.port());
  auto rc = t.open();
  ASSERT_FALSE(rc);
  EXPECT_EQ(rc.error().kind, ErrorKind::bad_config);
  EXPECT_NE(rc.error().message.find("rfc2217://127.0.0.1:" + peer.port() + ": the server refused the Com Port Control Option"),
            std::string::npos)
      << rc.error().message;
  EXPECT_FALSE(t.is_open());
}

TEST(Rfc2217Transport, AnotherBaudRateThanAskedIsABadConfigError) {
  Peer peer([](Peer& p) {
    Bytes replies = kReplies115200;
    replies[4] = 0x00, replies[5] = 0x00, replies[6] = 0x25, replies[7] = 0x80;  // 9600
    accept_negotiation(p, replies);
    p.read_until([](const ClientStream&) { return false; }, 500);
  });
  Rfc2217Transport t("127.0.0.1", peer.port());
  auto rc = t.open();
  ASSERT_FALSE(rc);
  EXPECT_EQ(rc.error().kind, ErrorKind::bad_config);
  EXPECT_NE(rc.error().message.find("the server set the port to 9600 8N1 when asked for 115200 8N1"), std::string::npos)
      << rc.error().message;
}

TEST(Rfc2217Transport, ASilentServerTimesOutNamingTheUrl) {
  Peer peer([](Peer& p) { p.read_until([](const ClientStream&) { return false; }, 1500); });
  Rfc2217Transport t("127.0.0.1", peer.port(), {}, 300);
  const auto t0 = Clock::now();
  auto rc = t.open();
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - t0).count();
  ASSERT_FALSE(rc);
  EXPECT_EQ(rc.error().kind, ErrorKind::timeout);
  EXPECT_NE(rc.error().message.find("no telnet negotiation within 300 ms (0 bytes received"), std::string::npos)
      << rc.error().message;
  EXPECT_LT(ms, 1500);
}

TEST(Rfc2217Transport, MidStreamTelnetTrafficNeverReachesTheDataAndIsAnswered) {
  const Bytes data = pattern(20000);
  std::promise<void> answered;
  Peer peer([&](Peer& p) {
    ASSERT_TRUE(accept_negotiation(p));
    const std::size_t before = p.in.raw.size();
    // Data in chunks, each followed by something the client must parse and keep out of it.
    const std::vector<Bytes> extras = {
        {IAC, SB, 44, 106, 0x10, IAC, SE},                 // LINESTATE: break detected
        {IAC, SB, 44, 107, 0xB0, IAC, SE},                 // MODEMSTATE
        {IAC, NOP},
        {IAC, DO, 24},                                     // TERMINAL-TYPE? no: WONT
        {IAC, SB, 44, 100, IAC, SE},                       // SIGNATURE? "rig"
        {IAC, SB, 44, 101, 0x00, 0x01, 0xC2, 0x00, IAC, SE},  // an unsolicited confirmation
    };
    for (std::size_t off = 0, k = 0; off < data.size(); off += 1000, ++k) {
      Bytes chunk;
      for (std::size_t i = off; i < std::min(off + 1000, data.size()); ++i) {
        chunk.push_back(data[i]);
        if (data[i] == IAC) chunk.push_back(IAC);
      }
      p.send(chunk);
      p.send(extras[k % extras.size()]);
    }
    // The client only reads, yet its answers arrive (the reader sends them when the line is free).
    EXPECT_TRUE(p.read_until([&](const ClientStream& s) {
      const Bytes late(s.raw.begin() + static_cast<std::ptrdiff_t>(before), s.raw.end());
      ClientStream l{late};
      return l.contains({IAC, WONT, 24}) && l.contains({IAC, SB, 44, 0, 'r', 'i', 'g', IAC, SE});
    }));
    answered.set_value();
  });
  Rfc2217Transport t("127.0.0.1", peer.port());
  ASSERT_TRUE(t.open());
  EXPECT_EQ(read_all(t, data.size()), data);
  ASSERT_EQ(answered.get_future().wait_for(std::chrono::seconds(3)), std::future_status::ready);
  const auto s = t.server_state();
  EXPECT_EQ(s.linestate_notifications, 4u);
  EXPECT_EQ(s.line_errors, 4u);
  EXPECT_EQ(s.modemstate, 0xB0);
  EXPECT_EQ(s.telnet_commands, 3u);
  EXPECT_GT(s.iac_bytes_in, 50u);
}

TEST(Rfc2217Transport, WritesHoldWhileTheServerSuspendsOurOutput) {
  const Bytes data = pattern(3000);
  std::promise<void> resume;
  std::atomic<bool> resumed{false};
  Peer peer([&](Peer& p) {
    ASSERT_TRUE(accept_negotiation(p));
    p.send({IAC, SB, 44, 108, IAC, SE});  // FLOWCONTROL-SUSPEND
    resume.get_future().wait();
    resumed = true;
    p.send({IAC, SB, 44, 109, IAC, SE});  // FLOWCONTROL-RESUME
    EXPECT_TRUE(p.read_until([&](const ClientStream& s) { return s.data().size() >= data.size(); }));
    EXPECT_EQ(p.in.data(), data);
  });
  Rfc2217Transport t("127.0.0.1", peer.port());
  ASSERT_TRUE(t.open());
  Bytes buf(64);
  const auto deadline = Clock::now() + std::chrono::seconds(3);
  while (!t.server_state().flow_suspended && Clock::now() < deadline) (void)t.read(buf, 50);
  ASSERT_TRUE(t.server_state().flow_suspended);
  const IoResult held = t.write(data, 100);
  EXPECT_EQ(held.status, IoStatus::timeout);
  EXPECT_EQ(held.bytes, 0u);
  // A reader thread sees RESUME while a write waits for it.
  std::atomic<bool> stop{false};
  std::thread reader([&] {
    Bytes b(64);
    while (!stop) (void)t.read(b, 20);
  });
  std::thread releaser([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the write below is waiting by now
    resume.set_value();
  });
  const IoResult w = t.write(data, 3000);
  EXPECT_EQ(w.status, IoStatus::data);
  EXPECT_EQ(w.bytes, data.size());
  EXPECT_TRUE(resumed.load());  // it did not go out before the server allowed it
  releaser.join();
  stop = true;
  reader.join();
}

TEST(Rfc2217Transport, AServerHangingUpIsClosed) {
  Peer peer([](Peer& p) {
    ASSERT_TRUE(accept_negotiation(p));
    p.send({0x01, 0x02});
    p.hang_up();
  });
  Rfc2217Transport t("127.0.0.1", peer.port());
  ASSERT_TRUE(t.open());
  EXPECT_EQ(read_all(t, 2), (Bytes{0x01, 0x02}));
  Bytes buf(16);
  IoResult r = t.read(buf, 1000);
  EXPECT_EQ(r.status, IoStatus::closed);
}

TEST(Rfc2217Transport, ConnectionRefusedIsNotFoundNamingTheUrl) {
  Rfc2217Transport t("127.0.0.1", "1", {}, 1000);  // nothing listens on port 1
  auto rc = t.open();
  ASSERT_FALSE(rc);
  EXPECT_EQ(rc.error().kind, ErrorKind::not_found);
  EXPECT_EQ(rc.error().message.rfind("rfc2217://127.0.0.1:1: ", 0), 0u) << rc.error().message;
}

TEST(NetworkPortString, Rfc2217AndTcpFormsParseWithOptions) {
  auto p = parse_port("rfc2217://bench-3.lab:4001");
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_EQ(p->kind, PortKind::rfc2217);
  EXPECT_EQ(p->path, "bench-3.lab");
  EXPECT_EQ(p->tcp_port, "4001");
  EXPECT_FALSE(p->baud);
  p = parse_port("rfc2217://[::1]:04001?baud=2000000");
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_EQ(p->path, "::1");
  EXPECT_EQ(p->tcp_port, "4001");
  EXPECT_EQ(p->baud, 2000000u);
  p = parse_port("tcp://127.0.0.1:65535");
  ASSERT_TRUE(p);
  EXPECT_EQ(p->tcp_port, "65535");
  // The URL's baud wins over the port options' (the scenario's); the rest come from them.
  PortOptions po;
  po.serial.baud = 9600;
  auto t = make_transport(*parse_port("rfc2217://h:1?baud=57600"), po);
  EXPECT_EQ(t->describe(), "rfc2217://h:1 57600 8N1");
  t = make_transport(*parse_port("rfc2217://h:1"), po);
  EXPECT_EQ(t->describe(), "rfc2217://h:1 9600 8N1");
}

TEST(NetworkPortString, OutOfRangeAndMalformedAreUsageErrorsNeverWrapped) {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"tcp://h:65536", "is not a TCP port number (1 to 65535)"},
      {"rfc2217://h:4294967297", "is not a TCP port number"},  // 2^32 + 1 would wrap to 1
      {"rfc2217://h:99999999999999999999999", "is not a TCP port number"},
      {"tcp://h:0", "is not a TCP port number"},
      {"tcp://h:-1", "is not a TCP port number"},
      {"tcp://h:+80", "is not a TCP port number"},
      {"tcp://h: 80", "is not a TCP port number"},
      {"tcp://h:", "needs HOST:PORT"},
      {"rfc2217://:4001", "needs HOST:PORT"},
      {"rfc2217://::1:4001", "an IPv6 host goes in brackets"},
      {"rfc2217://[::1:4001", "an IPv6 host goes in brackets"},
      {"tcp://h:4001?baud=115200", "tcp:// is a raw byte stream and takes no options"},
      {"rfc2217://h:4001?", "an empty option list"},
      {"rfc2217://h:4001?baud=0", "baud \"0\" is not a number from 50 to 12000000"},
      {"rfc2217://h:4001?baud=4294967296", "is not a number from 50"},  // 2^32 would wrap to 0
      {"rfc2217://h:4001?baud=12000001", "is not a number from 50"},
      {"rfc2217://h:4001?baud=", "is not a number from 50"},
      {"rfc2217://h:4001?baud=115200&parity=even", "unknown option \"parity\""},
  };
  for (const auto& [port, why] : bad) {
    auto p = parse_port(port);
    ASSERT_FALSE(p) << port;
    EXPECT_EQ(p.error().kind, ErrorKind::usage) << port;
    EXPECT_NE(p.error().message.find(why), std::string::npos) << port << " -> " << p.error().message;
    EXPECT_NE(p.error().message.find("rfc2217://HOST:PORT[?baud=N]"), std::string::npos) << p.error().message;
  }
}
