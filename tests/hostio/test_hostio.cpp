// hostio over real ptys and real loopback sockets (IPv4, and IPv6 ::1 where the machine has it).
#include <fcntl.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <boost/system/system_error.hpp>

#include "hostio/error.hpp"
#include "hostio/pty.hpp"
#include "hostio/tcp.hpp"

namespace {

namespace asio = boost::asio;
using asio::ip::tcp;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

// Reads n bytes from fd (blocking).
std::string read_n(int fd, std::size_t n) {
  std::string out;
  char buf[256];
  while (out.size() < n) {
    const ssize_t r = ::read(fd, buf, std::min(sizeof buf, n - out.size()));
    if (r <= 0) throw std::runtime_error(std::string("read: ") + std::strerror(errno));
    out.append(buf, static_cast<std::size_t>(r));
  }
  return out;
}

void write_all(int fd, const std::string& s) {
  ASSERT_EQ(::write(fd, s.data(), s.size()), static_cast<ssize_t>(s.size()));
}

}  // namespace

TEST(HostPort, SplitsEveryFormAndRefusesAmbiguity) {
  struct Case {
    const char* text;
    bool port_only;
    const char *host, *port, *error;
  };
  const Case cases[] = {
      {"lab-host:3001", false, "lab-host", "3001", ""},
      {"127.0.0.1:0", false, "127.0.0.1", "0", ""},
      {"[::1]:4001", false, "::1", "4001", ""},
      {"[fe80::1%eth0]:4001", false, "fe80::1%eth0", "4001", ""},
      {"localhost:http", false, "localhost", "http", ""},  // the port is the caller's to check
      {"::1:4001", false, "", "", "an IPv6 host goes in brackets"},
      {"[::1:4001", false, "", "", "an IPv6 host goes in brackets"},
      {"[]:4001", false, "", "", "an IPv6 host goes in brackets"},
      {"[::1]4001", false, "", "", "needs HOST:PORT"},
      {"[::1]:", false, "", "", "needs HOST:PORT"},
      {"host:", false, "", "", "needs HOST:PORT"},
      {":4001", false, "", "", "needs HOST:PORT"},
      {"4001", false, "", "", "needs HOST:PORT"},
      {"", false, "", "", "empty"},
      {":4001", true, "", "4001", ""},
      {"4001", true, "", "4001", ""},
      {"[::1]:0", true, "::1", "0", ""},
  };
  for (const Case& c : cases) {
    const hostio::HostPort hp = hostio::split_host_port(c.text, c.port_only);
    if (*c.error) {
      EXPECT_NE(hp.error.find(c.error), std::string::npos) << c.text << " -> " << hp.error;
    } else {
      EXPECT_EQ(hp.error, "") << c.text;
      EXPECT_EQ(hp.host, c.host) << c.text;
      EXPECT_EQ(hp.port, c.port) << c.text;
    }
  }
}

TEST(HostPort, JoinsWithBracketsAroundIpv6SoSplitGetsItBack) {
  EXPECT_EQ(hostio::join_host_port("127.0.0.1", "4001"), "127.0.0.1:4001");
  EXPECT_EQ(hostio::join_host_port("::1", "4001"), "[::1]:4001");
  EXPECT_EQ(hostio::join_host_port("lab-host", "3001"), "lab-host:3001");
  for (const char* host : {"::1", "10.0.0.7", "fe80::2:3", "board-7"}) {
    const auto hp = hostio::split_host_port(hostio::join_host_port(host, "99"));
    EXPECT_EQ(hp.host, host);
    EXPECT_EQ(hp.port, "99");
  }
  EXPECT_EQ(hostio::tcp_url({asio::ip::make_address("::1"), 4001}), "tcp://[::1]:4001");
  EXPECT_EQ(hostio::tcp_url({asio::ip::make_address("127.0.0.1"), 80}), "tcp://127.0.0.1:80");
}

// listen, connect, bytes both ways, for each way of naming the loopback
TEST(Tcp, ListenAndConnectOnEveryLoopbackName) {
  std::vector<std::string> hosts = {"127.0.0.1", "localhost"};
  if (hostio::ipv6_loopback_available()) hosts.push_back("::1");
  else std::fprintf(stderr, "IPv6 loopback ::1 not available here: its case is skipped\n");
  for (const std::string& host : hosts) {
    SCOPED_TRACE(host);
    asio::io_context server_io;
    tcp::acceptor acceptor = hostio::tcp_listen(server_io, host, 0, 1);
    const tcp::endpoint local = acceptor.local_endpoint();
    EXPECT_NE(local.port(), 0);
    EXPECT_TRUE(local.address().is_loopback()) << local.address().to_string();
    if (host == "::1") {
      EXPECT_EQ(hostio::tcp_url(local).rfind("tcp://[::1]:", 0), 0u);
    }
    std::thread server([&] {
      tcp::socket s = acceptor.accept();
      char buf[5];
      asio::read(s, asio::buffer(buf));
      asio::write(s, asio::buffer(buf));
    });
    asio::io_context io;
    tcp::socket client(io);
    const auto ec = hostio::tcp_connect(io, client, host, std::to_string(local.port()), 3000ms);
    ASSERT_FALSE(ec) << ec.message();
    tcp::no_delay nd;
    client.get_option(nd);
    EXPECT_TRUE(nd.value());
    asio::write(client, asio::buffer("hello", 5));
    char back[5];
    asio::read(client, asio::buffer(back));
    EXPECT_EQ(std::string(back, 5), "hello");
    server.join();
  }
}

TEST(Tcp, RefusedConnectionAndUnknownHostAreErrors) {
  unsigned short port = 0;
  {
    asio::io_context io;
    tcp::acceptor a = hostio::tcp_listen(io, "127.0.0.1", 0, 1);
    port = a.local_endpoint().port();
  }  // closed: nothing listens there now
  asio::io_context io;
  tcp::socket s(io);
  EXPECT_EQ(hostio::tcp_connect(io, s, "127.0.0.1", std::to_string(port), 3000ms), asio::error::connection_refused);
  EXPECT_FALSE(s.is_open());
  EXPECT_TRUE(hostio::tcp_connect(io, s, "no-such-host.invalid", "80", 3000ms));
  try {
    (void)hostio::tcp_listen(io, "no-such-host.invalid", 0, 1);
    ADD_FAILURE() << "listening on an unknown host succeeded";
  } catch (const boost::system::system_error& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-host.invalid:0"), std::string::npos) << e.what();
  }
}

TEST(Pty, BothSidesRawAndBytesPassUnchanged) {
  hostio::Pty pty = hostio::open_pty(115200);
  ASSERT_TRUE(pty.master);
  ASSERT_TRUE(pty.slave);
  EXPECT_EQ(pty.slave_path.rfind("/dev/pts/", 0), 0u) << pty.slave_path;
  EXPECT_TRUE(::isatty(pty.slave.get()));
  EXPECT_NE(::fcntl(pty.slave.get(), F_GETFD) & FD_CLOEXEC, 0);
  termios tio{};
  ASSERT_EQ(::tcgetattr(pty.slave.get(), &tio), 0);
  EXPECT_EQ(tio.c_lflag & (ICANON | ECHO | ISIG | IEXTEN), 0u);
  EXPECT_EQ(tio.c_oflag & OPOST, 0u);
  EXPECT_EQ(tio.c_iflag & (ICRNL | IXON | ISTRIP), 0u);
  EXPECT_EQ(tio.c_cflag & (PARENB | CSTOPB | CRTSCTS), 0u);
  EXPECT_EQ(tio.c_cflag & CSIZE, static_cast<tcflag_t>(CS8));
  EXPECT_NE(tio.c_cflag & CLOCAL, 0u);
  EXPECT_EQ(tio.c_cc[VMIN], 1);
  EXPECT_EQ(tio.c_cc[VTIME], 0);
  EXPECT_EQ(::cfgetospeed(&tio), static_cast<speed_t>(B115200));
  // the bytes a line discipline would change: CR, LF, ^C, ^S, ^D, 0x00, 0xFF
  const std::string bytes("\r\n\x03\x13\x04\x00\xff", 7);
  write_all(pty.master.get(), bytes);
  EXPECT_EQ(read_n(pty.slave.get(), bytes.size()), bytes);
  write_all(pty.slave.get(), bytes);
  EXPECT_EQ(read_n(pty.master.get(), bytes.size()), bytes);
}

TEST(Pty, MakeRawRefusesWhatIsNoTtyAndUnknownSpeeds) {
  int p[2];
  ASSERT_EQ(::pipe(p), 0);
  try {
    hostio::make_raw(p[0], std::nullopt, "the pipe");
    ADD_FAILURE() << "a pipe was made raw";
  } catch (const hostio::Error& e) {
    EXPECT_EQ(e.errno_value(), ENOTTY);
    EXPECT_EQ(e.operation(), "tcgetattr the pipe");
  }
  ::close(p[0]);
  ::close(p[1]);
  hostio::Pty pty = hostio::open_pty();
  EXPECT_THROW(hostio::make_raw(pty.slave.get(), 12345u, "x"), std::invalid_argument);
}

TEST(Pty, WaitDrainedReturnsOnceTheReaderHasReadOrAtTheLimit) {
  hostio::Pty pty = hostio::open_pty();
  const std::string bytes(300, 'x');
  write_all(pty.master.get(), bytes);
  std::atomic<bool> read_all{false};
  std::thread reader([&] {
    std::this_thread::sleep_for(100ms);  // a host that reads late
    (void)read_n(pty.slave.get(), bytes.size());
    read_all = true;
  });
  hostio::wait_drained(pty.slave.get(), 5000ms);
  EXPECT_TRUE(read_all.load());  // it waited for the reader, not just for the limit's lack
  reader.join();

  // nobody reads: it gives up at the limit, and the bytes are still there
  write_all(pty.master.get(), bytes);
  const auto t0 = Clock::now();
  hostio::wait_drained(pty.slave.get(), 200ms);
  EXPECT_GE(Clock::now() - t0, 200ms);
  int unread = 0;
  ASSERT_EQ(::ioctl(pty.slave.get(), FIONREAD, &unread), 0);
  EXPECT_EQ(unread, static_cast<int>(bytes.size()));
}

TEST(Fd, OwnsAndReleases) {
  int p[2];
  ASSERT_EQ(::pipe(p), 0);
  {
    hostio::Fd a(p[0]);
    hostio::Fd b = std::move(a);
    EXPECT_FALSE(a);
    EXPECT_EQ(b.get(), p[0]);
  }
  EXPECT_EQ(::fcntl(p[0], F_GETFD), -1);  // closed by b
  hostio::Fd c(p[1]);
  EXPECT_EQ(c.release(), p[1]);
  EXPECT_NE(::fcntl(p[1], F_GETFD), -1);  // released, not closed
  ::close(p[1]);
}
