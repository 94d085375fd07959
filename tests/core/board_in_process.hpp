// The emulator's board code (vc33_board: the real firmware and filter core) served on one end of
// an in-process loopback transport, so a whole run needs no process, pty or socket.
#pragma once

#include <atomic>
#include <memory>
#include <thread>
#include <vector>

#include <spdlog/logger.h>
#include <spdlog/sinks/null_sink.h>

#include "board.hpp"
#include "drivers/loopback_transport.hpp"
#include "rig/core/phases.hpp"

class BoardInProcess {
 public:
  explicit BoardInProcess(vc33::BoardOptions options = {})
      : board_(std::move(options), std::make_shared<spdlog::logger>("board", std::make_shared<spdlog::sinks::null_sink_mt>())) {}
  ~BoardInProcess() { stop(); }
  BoardInProcess(const BoardInProcess&) = delete;
  BoardInProcess& operator=(const BoardInProcess&) = delete;

  // A transport factory for RunEnvironment: each call powers the board on behind a new loopback
  // pair and returns the host's end.
  rig::core::TransportFactory factory() {
    return [this](const std::string&, const drivers::PortOptions&)
               -> drivers::Expected<std::unique_ptr<drivers::Transport>, drivers::Error> {
      stop();
      auto [host, board_end] = drivers::make_loopback_pair();
      end_ = std::move(board_end);
      stop_ = false;
      thread_ = std::thread([this] { serve(); });
      return std::unique_ptr<drivers::Transport>(std::move(host));
    };
  }
  const vc33::Board& board() const { return board_; }

 private:
  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  void flush() {
    const auto out = board_.pending_output();
    if (out.empty()) return;
    (void)end_->write(out, 1000);
    board_.take_output(out.size());
  }
  void serve() {
    board_.power_on();
    flush();
    std::vector<std::uint8_t> buf(4096);
    while (!stop_) {
      const drivers::IoResult r = end_->read(buf, 5);
      if (r.status == drivers::IoStatus::closed || r.status == drivers::IoStatus::error) return;
      if (r.status != drivers::IoStatus::data) continue;
      (void)board_.receive(std::span<const std::uint8_t>(buf.data(), r.bytes));
      flush();
    }
  }

  vc33::Board board_;
  std::unique_ptr<drivers::LoopbackTransport> end_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
};
