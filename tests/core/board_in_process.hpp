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
  // `options.reset_after_samples` reboots the board once; `reboot_every` > 0 makes every boot
  // reboot after that many samples (a board that keeps resetting).
  explicit BoardInProcess(vc33::BoardOptions options = {}, std::uint64_t reboot_every = 0)
      : options_(options), reboot_every_(reboot_every) {
    if (reboot_every_) options_.reset_after_samples = reboot_every_;
    board_ = std::make_unique<vc33::Board>(options_, log_);
  }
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
  const vc33::Board& board() const { return *board_; }

 private:
  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  void flush() {
    const auto out = board_->pending_output();
    if (out.empty()) return;
    (void)end_->write(out, 1000);
    board_->take_output(out.size());
  }
  // The emulator's board reboots once (reset_after_samples); for the next reboot, a board in the
  // state that boot left (its boot HELLO is already on the line) that will reboot again.
  void arm_next_reboot() {
    if (!reboot_every_ || board_->boot_count() == options_.boot_count) return;
    flush();
    vc33::BoardOptions next = options_;
    next.boot_count = board_->boot_count();
    options_ = next;
    board_ = std::make_unique<vc33::Board>(next, log_);
    board_->power_on();
    board_->discard_output();
  }
  void serve() {
    board_->power_on();
    flush();
    std::vector<std::uint8_t> buf(4096);
    while (!stop_) {
      const drivers::IoResult r = end_->read(buf, 5);
      if (r.status == drivers::IoStatus::closed || r.status == drivers::IoStatus::error) return;
      if (r.status != drivers::IoStatus::data) continue;
      (void)board_->receive(std::span<const std::uint8_t>(buf.data(), r.bytes));
      flush();
      arm_next_reboot();
    }
  }

  std::shared_ptr<spdlog::logger> log_ =
      std::make_shared<spdlog::logger>("board", std::make_shared<spdlog::sinks::null_sink_mt>());
  vc33::BoardOptions options_;
  std::uint64_t reboot_every_ = 0;
  std::unique_ptr<vc33::Board> board_;
  std::unique_ptr<drivers::LoopbackTransport> end_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
};
