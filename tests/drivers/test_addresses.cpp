// Network addresses end to end over real sockets: bracketed IPv6 and `localhost` in tcp:// and
// rfc2217:// port strings, vc33-emu listening on them and printing an address the rig parses,
// and what a spawned emulator writes on stderr: quoted when it fails to start, passed on after.
// IPv6 cases need the loopback ::1 and are skipped with a message where it is absent.
#include <fcntl.h>
#include <unistd.h>

#include <string>
#include <thread>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <gtest/gtest.h>

#include "drivers/emulator_transport.hpp"
#include "drivers/link_session.hpp"
#include "drivers/open_transport.hpp"
#include "hostio/tcp.hpp"
#include "support.hpp"

using namespace drivers;
namespace asio = boost::asio;
using asio::ip::tcp;

namespace {

#define REQUIRE_IPV6()                                                                     \
  do {                                                                                     \
    if (!hostio::ipv6_loopback_available()) GTEST_SKIP() << "IPv6 loopback ::1 not available here";     \
  } while (0)

// An echo server for one connection on `address` (port 0), in a thread.
struct EchoServer {
  asio::io_context io;
  tcp::acceptor acceptor;
  std::thread thread;
  explicit EchoServer(const std::string& address) : acceptor(io, {asio::ip::make_address(address), 0}) {
    thread = std::thread([this] {
      tcp::socket s = acceptor.accept();
      std::uint8_t buf[4];
      asio::read(s, asio::buffer(buf));
      asio::write(s, asio::buffer(buf));
    });
  }
  ~EchoServer() { thread.join(); }
  std::string port() const { return std::to_string(acceptor.local_endpoint().port()); }
};

void expect_echo(Transport& t) {
  const std::vector<std::uint8_t> out = {0x00, 0x11, 0xFF, 0x42};
  ASSERT_EQ(t.write(out, 2000).status, IoStatus::data);
  std::vector<std::uint8_t> got, buf(16);
  while (got.size() < out.size()) {
    const IoResult r = t.read(buf, 2000);
    ASSERT_EQ(r.status, IoStatus::data);
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(r.bytes));
  }
  EXPECT_EQ(got, out);
}

// A HELLO round trip through a session on `t`: the board answers on this address.
void expect_handshake(Transport& t) {
  LinkSession s(t);
  auto hello = s.handshake();
  ASSERT_TRUE(hello) << hello.error().message;
  EXPECT_EQ(hello->proto_version, kProtocolVersion);
}

}  // namespace

TEST(Addresses, BracketedIpv6ParsesInBothSchemes) {
  auto tcp_port = parse_port("tcp://[::1]:4001");
  ASSERT_TRUE(tcp_port) << tcp_port.error().message;
  EXPECT_EQ(tcp_port->kind, PortKind::tcp);
  EXPECT_EQ(tcp_port->path, "::1");
  EXPECT_EQ(tcp_port->tcp_port, "4001");
  auto rfc = parse_port("rfc2217://[fe80::1]:04001?baud=57600");
  ASSERT_TRUE(rfc) << rfc.error().message;
  EXPECT_EQ(rfc->path, "fe80::1");
  EXPECT_EQ(rfc->tcp_port, "4001");
  EXPECT_EQ(rfc->baud, 57600u);
  // described as written, so the description is a port string again
  EXPECT_EQ(make_transport(*tcp_port)->describe(), "tcp://[::1]:4001");
  EXPECT_EQ(make_transport(*rfc)->describe().rfind("rfc2217://[fe80::1]:4001 ", 0), 0u);
}

TEST(Addresses, TcpToIpv6LoopbackCarriesBytes) {
  REQUIRE_IPV6();
  EchoServer server("::1");
  auto t = open_transport("tcp://[::1]:" + server.port());
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_EQ((*t)->describe(), "tcp://[::1]:" + server.port());
  expect_echo(**t);
}

TEST(Addresses, TcpToLocalhostByNameCarriesBytes) {
  EchoServer server("127.0.0.1");
  auto t = open_transport("tcp://localhost:" + server.port());
  ASSERT_TRUE(t) << t.error().message;
  expect_echo(**t);
}

TEST(Addresses, ConnectErrorsNameTheBracketedAddress) {
  REQUIRE_IPV6();
  std::string port;
  {
    EchoServer probe("::1");
    port = probe.port();
    auto t = open_transport("tcp://[::1]:" + port);  // let the echo thread finish
    ASSERT_TRUE(t);
    expect_echo(**t);
  }
  auto refused = open_transport("tcp://[::1]:" + port);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().kind, ErrorKind::not_found);
  EXPECT_NE(refused.error().message.find("tcp://[::1]:" + port), std::string::npos) << refused.error().message;
}

// vc33-emu --tcp [::1]:0 prints tcp://[::1]:PORT; the rig parses it and talks to the board.
TEST(Addresses, EmulatorOnIpv6PrintsAnAddressTheRigUses) {
  REQUIRE_EMULATOR();
  REQUIRE_IPV6();
  EmulatorOptions eo{drivers_test::emulator_path(), {}, true, 5000, 1000};
  eo.tcp_address = "[::1]:0";
  EmulatorTransport emu(eo);
  auto rc = emu.open();
  ASSERT_TRUE(rc) << rc.error().message;
  EXPECT_EQ(emu.pty_path().rfind("tcp://[::1]:", 0), 0u) << emu.pty_path();
  // the transport connected through parse_port; the same string as a --port says so too
  auto parsed = parse_port(emu.pty_path());
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_EQ(parsed->kind, PortKind::tcp);
  EXPECT_EQ(parsed->path, "::1");
  expect_handshake(emu);
}

TEST(Addresses, EmulatorOnLocalhostListens) {
  REQUIRE_EMULATOR();
  EmulatorOptions eo{drivers_test::emulator_path(), {}, true, 5000, 1000};
  eo.tcp_address = "localhost:0";
  EmulatorTransport emu(eo);
  auto rc = emu.open();
  ASSERT_TRUE(rc) << rc.error().message;  // it said "Invalid argument" and exited 2
  auto parsed = parse_port(emu.pty_path());
  ASSERT_TRUE(parsed) << emu.pty_path();
  EXPECT_EQ(parsed->kind, PortKind::tcp);
  expect_handshake(emu);
}

TEST(Addresses, EmulatorArgumentErrorIsQuotedInTheError) {
  REQUIRE_EMULATOR();
  for (const std::vector<std::string>& args : {std::vector<std::string>{"--defect", "nonsense"},
                                               std::vector<std::string>{"--baud", "fast"}}) {
    EmulatorTransport emu(EmulatorOptions{drivers_test::emulator_path(), args, false, 5000, 1000});
    auto rc = emu.open();
    ASSERT_FALSE(rc);
    EXPECT_EQ(rc.error().kind, ErrorKind::spawn);
    const std::string& m = rc.error().message;
    EXPECT_NE(m.find("exit status 2"), std::string::npos) << m;
    EXPECT_NE(m.find("it said: "), std::string::npos) << m;
    EXPECT_NE(m.find(args[0]), std::string::npos) << m;  // CLI11's message names the option and the value
    EXPECT_NE(m.find(args[1]), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;  // one line
  }
  EmulatorOptions eo{drivers_test::emulator_path(), {}, true, 5000, 1000};
  eo.tcp_address = "::1:0";
  EmulatorTransport bad(eo);
  auto rc = bad.open();
  ASSERT_FALSE(rc);
  EXPECT_NE(rc.error().message.find("an IPv6 host goes in brackets"), std::string::npos) << rc.error().message;
}

// Once it runs, the emulator's stderr reaches ours, its start-up lines included, as when it
// inherited our stderr.
TEST(Addresses, RunningEmulatorStderrIsPassedOn) {
  REQUIRE_EMULATOR();
  int p[2];
  ASSERT_EQ(::pipe2(p, O_CLOEXEC), 0);
  const int saved = ::dup(STDERR_FILENO);
  ASSERT_GE(saved, 0);
  ::dup2(p[1], STDERR_FILENO);
  {
    EmulatorTransport emu(EmulatorOptions{drivers_test::emulator_path(), {"--log-level", "info"}, false, 5000, 1000});
    const bool opened = static_cast<bool>(emu.open());
    emu.close();  // the child exits; everything it wrote has been copied once close returns
    ::dup2(saved, STDERR_FILENO);
    ::close(saved);
    ASSERT_TRUE(opened);
  }
  ::close(p[1]);
  std::string text;
  char buf[4096];
  for (ssize_t n; (n = ::read(p[0], buf, sizeof buf)) > 0;) text.append(buf, static_cast<std::size_t>(n));
  ::close(p[0]);
  EXPECT_NE(text.find("[vc33-emu] [info] serving on pty /dev/"), std::string::npos) << text;  // before the path line
  EXPECT_NE(text.find("signal 15 received: exiting"), std::string::npos) << text;           // at the end
}
