#include "link.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <vector>

#include <boost/asio.hpp>
#include <fmt/format.h>

#include "hostio/pty.hpp"
#include "hostio/tcp.hpp"

namespace vc33 {
namespace {

namespace asio = boost::asio;
using asio::awaitable;
using asio::use_awaitable;
using Clock = std::chrono::steady_clock;

// A UART line at 8N1: every byte occupies 10 bit times. Transfers are cut into chunks of about
// 5 ms of line time; after each chunk the next waits until the line would be free again, so over
// any transfer the rate exceeds baud/10 by at most two chunks (one of them the lateness credit).
class Pacer {
 public:
  explicit Pacer(std::uint32_t baud) : baud_(baud) {}
  bool paced() const { return baud_ != 0; }
  std::size_t chunk() const { return std::clamp<std::size_t>(baud_ / 10 / 200, 1, 4096); }
  std::chrono::nanoseconds line_time(std::size_t bytes) const {
    return std::chrono::nanoseconds(static_cast<std::int64_t>(bytes) * 10'000'000'000LL / baud_);
  }
  void sent(std::size_t n) {
    const auto now = Clock::now();
    // Lateness of up to one chunk (timer wake-up, the write itself) is kept as credit, not lost:
    // resetting the schedule to `now` after every wait ran the line ~7 % slow at 115200. Only an
    // idle line (no data for longer than a chunk) restarts the schedule.
    const auto slack = line_time(chunk());
    if (free_at_ + slack < now) free_at_ = now - slack;
    free_at_ += line_time(n);
  }
  awaitable<void> wait_line(asio::steady_timer& timer) const {
    if (Clock::now() < free_at_) {
      timer.expires_at(free_at_);
      co_await timer.async_wait(use_awaitable);
    }
  }

 private:
  std::uint32_t baud_;
  Clock::time_point free_at_ = Clock::now();
};

enum class SessionEnd { disconnected, exit_requested, died };

// Waits until someone cancels the timer (a one-shot wake-up between the two coroutines; the
// waker always changes the shared state first, and nothing runs between our check and our wait).
awaitable<void> wait_wake(asio::steady_timer& timer) {
  timer.expires_at(Clock::time_point::max());
  boost::system::error_code ec;
  co_await timer.async_wait(asio::redirect_error(use_awaitable, ec));
}

// Waits until `at` or until someone cancels the timer, whichever comes first.
awaitable<void> wait_until(asio::steady_timer& timer, Clock::time_point at) {
  timer.expires_at(at);
  boost::system::error_code ec;
  co_await timer.async_wait(asio::redirect_error(use_awaitable, ec));
}

// One connected line: a reader (line -> board) and a writer (board -> line), full duplex, each
// paced separately. The reader stops taking input while the board's output backlog is large.
template <class Stream>
class Session {
 public:
  Session(Stream& stream, Board& board, std::uint32_t baud, spdlog::logger& log)
      : stream_(stream), board_(board), rx_(baud), tx_(baud), log_(log),
        rx_timer_(stream.get_executor()), tx_timer_(stream.get_executor()),
        reader_wake_(stream.get_executor()), writer_wake_(stream.get_executor()),
        writer_done_wake_(stream.get_executor()) {}

  awaitable<SessionEnd> run() {
    auto ex = co_await asio::this_coro::executor;
    asio::co_spawn(ex, writer(), [this](std::exception_ptr e) {
      if (e) {
        fail("write");
      }
      writer_done_ = true;
      writer_done_wake_.cancel();
    });
    try {
      co_await reader();
    } catch (const boost::system::system_error& e) {
      if (!broken_) log_.info("line closed ({})", e.code().message());
      fail("read");
    }
    reader_done_ = true;
    writer_wake_.cancel();
    while (!writer_done_) co_await wait_wake(writer_done_wake_);
    if (broken_) co_return SessionEnd::disconnected;
    co_return event_ == BoardEvent::died ? SessionEnd::died : SessionEnd::exit_requested;
  }

 private:
  static constexpr std::size_t kBacklogBytes = 1u << 18;

  void fail(const char* /*where*/) {
    if (broken_) return;
    broken_ = true;
    boost::system::error_code ec;
    stream_.cancel(ec);  // wakes the other side's pending read/write
    reader_wake_.cancel();
    writer_wake_.cancel();
  }

  awaitable<void> reader() {
    std::vector<std::uint8_t> buf(rx_.paced() ? rx_.chunk() : (1u << 16));
    for (;;) {
      while (board_.queued_output_bytes() > kBacklogBytes && !broken_) {
        co_await wait_wake(reader_wake_);
      }
      if (broken_) co_return;
      const std::size_t n = co_await stream_.async_read_some(asio::buffer(buf), use_awaitable);
      if (rx_.paced()) {
        // the last of these bytes is on the board only when the line has carried them all
        rx_.sent(n);
        co_await rx_.wait_line(rx_timer_);
      }
      event_ = board_.receive({buf.data(), n}, Clock::now());
      writer_wake_.cancel();
      if (event_ != BoardEvent::none) co_return;
    }
  }

  awaitable<void> writer() {
    std::vector<std::uint8_t> buf;
    for (;;) {
      if (broken_) co_return;
      const auto now = Clock::now();
      const auto pending = board_.pending_output(now);
      if (pending.empty()) {
        // --realtime: a reply whose CPU time has not passed yet is still being computed
        if (const auto ready_at = board_.next_output_after(now)) {
          co_await wait_until(writer_wake_, *ready_at);
          continue;
        }
        if (reader_done_) co_return;
        co_await wait_wake(writer_wake_);
        continue;
      }
      const std::size_t n = tx_.paced() ? std::min(pending.size(), tx_.chunk()) : pending.size();
      // copy: the board may append (and reallocate) while this write is in flight
      buf.assign(pending.begin(), pending.begin() + static_cast<std::ptrdiff_t>(n));
      board_.take_output(n);
      reader_wake_.cancel();
      if (tx_.paced()) co_await tx_.wait_line(tx_timer_);
      co_await asio::async_write(stream_, asio::buffer(buf), use_awaitable);
      if (tx_.paced()) tx_.sent(n);
    }
  }

  Stream& stream_;
  Board& board_;
  Pacer rx_, tx_;
  spdlog::logger& log_;
  asio::steady_timer rx_timer_, tx_timer_, reader_wake_, writer_wake_, writer_done_wake_;
  bool reader_done_ = false, writer_done_ = false, broken_ = false;
  BoardEvent event_ = BoardEvent::none;
};

void print_address(const std::string& address) {
  std::fputs(address.c_str(), stdout);
  std::fputc('\n', stdout);
  std::fflush(stdout);
}

}  // namespace

int serve(Board& board, const LinkOptions& link, const std::shared_ptr<spdlog::logger>& log) {
  std::signal(SIGPIPE, SIG_IGN);
  asio::io_context io(1);
  int exit_code = kEmuExitOk;
  std::chrono::milliseconds linger{0};
  auto finish = [&](int code, std::chrono::milliseconds linger_for = std::chrono::milliseconds(2000)) {
    exit_code = code;
    linger = linger_for;
    io.stop();
  };

  asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code& ec, int signo) {
    if (ec) return;
    log->info("signal {} received: exiting", signo);
    board.log_stats();
    finish(kEmuExitOk, std::chrono::milliseconds(200));
  });

  auto end_session = [&](SessionEnd end) {
    if (end == SessionEnd::died) {
      board.log_stats();
      finish(kEmuExitDied);
    } else if (end == SessionEnd::exit_requested) {
      board.log_stats();
      finish(kEmuExitOk);
    }
  };

  // The slave stays open for the process's life: the line never hangs up between host connections.
  hostio::Pty pty;
  std::unique_ptr<asio::posix::stream_descriptor> master;
  std::unique_ptr<asio::ip::tcp::acceptor> acceptor;
  try {
    if (link.use_pty) {
      pty = hostio::open_pty();
      master = std::make_unique<asio::posix::stream_descriptor>(io, ::dup(pty.master.get()));
      print_address(pty.slave_path);
      log->info("serving on pty {}{}", pty.slave_path,
                link.baud ? fmt::format(" paced at {} baud", link.baud) : std::string(" unpaced"));
    } else {
      acceptor = std::make_unique<asio::ip::tcp::acceptor>(hostio::tcp_listen(io, link.tcp_host, link.tcp_port, 1));
      const std::string url = hostio::tcp_url(acceptor->local_endpoint());
      print_address(url);
      log->info("listening on {}{}", url, link.baud ? fmt::format(" paced at {} baud", link.baud) : std::string(" unpaced"));
    }
  } catch (const std::exception& e) {
    log->error("cannot set up the link: {}", e.what());
    return kEmuExitError;
  }

  board.power_on();

  if (master) {
    asio::co_spawn(
        io,
        [&]() -> awaitable<void> {
          Session<asio::posix::stream_descriptor> session(*master, board, link.baud, *log);
          const SessionEnd end = co_await session.run();
          if (end == SessionEnd::disconnected) {
            log->error("pty master failed");
            board.log_stats();
            finish(kEmuExitError);
          } else {
            end_session(end);
          }
        },
        asio::detached);
  } else {
    // nothing is connected at power-on: the boot output goes nowhere, as on an unplugged UART
    board.discard_output();
    asio::co_spawn(
        io,
        [&]() -> awaitable<void> {
          for (;;) {
            asio::ip::tcp::socket socket = co_await acceptor->async_accept(use_awaitable);
            hostio::set_low_latency(socket);
            boost::system::error_code ec;
            const auto peer = socket.remote_endpoint(ec);
            log->info("client connected from {}", hostio::join_host_port(peer.address().to_string(), std::to_string(peer.port())));
            Session<asio::ip::tcp::socket> session(socket, board, link.baud, *log);
            const SessionEnd end = co_await session.run();
            board.discard_output();  // bytes sent to nobody
            if (end != SessionEnd::disconnected) {
              end_session(end);
              co_return;
            }
            log->info("client disconnected; board state kept, waiting for the next client");
          }
        },
        [&](std::exception_ptr e) {
          if (!e) return;
          try {
            std::rethrow_exception(e);
          } catch (const std::exception& ex) {
            log->error("tcp server failed: {}", ex.what());
          }
          finish(kEmuExitError);
        });
  }

  io.run();
  // Closing the master discards what the host has not read yet: give it time to read it.
  if (link.use_pty && pty.slave) hostio::wait_drained(pty.slave.get(), linger);
  log->flush();
  return exit_code;
}

}  // namespace vc33
