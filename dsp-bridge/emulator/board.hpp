// The emulated board: the real firmware (fw_main.c) over a host HAL whose UART is a byte buffer.
// Knows nothing of file descriptors or time: link.cpp moves the bytes and paces them.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <spdlog/logger.h>

extern "C" {
#include "fw_kf_ops.h"
#include "fw_main.h"
}

#include "defects.hpp"

namespace vc33 {

struct BoardOptions {
  Arith arith = Arith::c3x;
  std::uint32_t board_id = 1;
  std::uint32_t fw_version = 0x00010000;   // major << 16 | minor
  std::uint32_t boot_count = 1;            // reported at the first boot; +1 per simulated reset
  std::uint32_t cpu_hz = 150'000'000;      // CPU clock (HELLO); VC33: 2 clocks per instruction cycle
  std::string boot_banner;                 // bytes the board prints before its boot HELLO
  std::uint64_t exit_after_frames = 0;     // 0 = never
  std::uint64_t die_after_samples = 0;     // 0 = never
  std::uint64_t reset_after_samples = 0;   // 0 = never
  double sample_rate_hz = 100.0;           // cycle-budget report; slow's budget when dt = 0
  Defects defects;                         // --defect: none = a good board
  bool realtime = false;                   // --realtime: a reply leaves when its CPU time is spent
};

// What receive() asks the link to do after the bytes it consumed.
enum class BoardEvent {
  none,
  exit_requested,  // --exit-after-frames reached: flush the output, then exit 0
  died,            // --die-after-samples reached: flush the output, then exit 3 (the fatal
                   // batch's reply and all later input are lost)
};

class Board {
 public:
  using Clock = std::chrono::steady_clock;
  struct Totals {
    std::uint64_t samples = 0, cycles = 0, crc_errors = 0, framing_errors = 0;
    std::uint64_t naks = 0, replays = 0, errors_sent = 0;
  };
  Board(BoardOptions options, std::shared_ptr<spdlog::logger> log);
  Board(const Board&) = delete;
  Board& operator=(const Board&) = delete;

  // Power on: boot banner, then the firmware's unsolicited HELLO (seq 0), into output().
  void power_on();

  // Bytes arrived on the board's UART at `arrival` (with realtime: the board's CPU starts on a
  // request no earlier than that, and after it finished the previous one; arrival times must not
  // go backwards, a later call with an earlier time counts as simultaneous). Replies are appended
  // to the output buffer. Stops early on an event; then the rest of `bytes` is never seen by the
  // firmware. Without a time: now.
  BoardEvent receive(std::span<const std::uint8_t> bytes, Clock::time_point arrival);
  BoardEvent receive(std::span<const std::uint8_t> bytes) { return receive(bytes, Clock::now()); }

  // Bytes the board has transmitted by `now` and the link has not yet taken. Without realtime
  // every byte is transmitted as soon as the firmware wrote it; with realtime a reply is
  // transmitted when the CPU time of its request (FILTERED.cycles / (cpu_hz / 2)) has passed.
  std::span<const std::uint8_t> pending_output(Clock::time_point now) const;
  std::span<const std::uint8_t> pending_output() const { return pending_output(Clock::now()); }
  // The first time after `now` at which more output becomes ready (realtime only), if any.
  std::optional<Clock::time_point> next_output_after(Clock::time_point now) const;
  // Every byte written by the firmware and not yet taken, ready or not.
  std::size_t queued_output_bytes() const { return out_.size() - out_taken_; }
  void take_output(std::size_t n);
  void discard_output();

  // Final statistics (spdlog info): samples, frames, errors, resets, cycles against the budget.
  void log_stats() const;

  std::uint64_t samples_total() const { return prev_.samples + fw_.samples_filtered; }
  std::uint32_t boot_count() const { return fw_.info.boot_count; }
  std::uint64_t boots() const { return boots_; }
  Totals totals() const;  // over every boot of this process
  const BoardOptions& options() const { return opt_; }

 private:
  // Output bytes up to absolute position `end` are transmitted at `at` (realtime).
  struct Release {
    std::uint64_t end;
    Clock::time_point at;
  };

  static void hal_write(void* ctx, const dsp_u8* bytes, std::size_t n);
  static void hal_trace(void* ctx, int event, const wire_frame* frame, long detail);
  void boot();                    // boot banner, fw_init (unsolicited HELLO)
  void reboot(const char* why);   // a simulated reset: state lost, boot_count + 1
  BoardEvent after_frame(std::size_t out_before);
  void account_cpu(Clock::time_point arrival, std::uint64_t cycles);
  std::uint64_t out_end() const { return out_base_ + out_.size(); }

  BoardOptions opt_;
  std::shared_ptr<spdlog::logger> log_;
  const fw_filter_ops* ops_;
  fw_kf_storage filter_{};
  std::unique_ptr<DefectiveFilter> defective_;  // the filter path of --defect, if any
  fw_state fw_{};
  fw_hal hal_{};
  std::vector<std::uint8_t> out_;
  std::size_t out_taken_ = 0;
  std::uint64_t out_base_ = 0;      // absolute position of out_[0]
  std::deque<Release> releases_;    // realtime: ready times of the output not yet taken
  Clock::time_point cpu_free_at_{};  // realtime: when the CPU finishes what it was given
  Clock::time_point last_arrival_{};
  double cpu_busy_s_ = 0.0;          // realtime: modelled CPU time spent
  double worst_queue_s_ = 0.0;       // realtime: longest a request waited for the CPU
  bool reset_done_ = false;

  Totals prev_;  // totals over earlier boots (fw_state counts since its own boot only)
  std::uint32_t cycles_max_per_sample_ = 0;
  std::uint64_t frames_in_ = 0, frames_out_ = 0, boots_ = 0;
};

// CPU time of `cycles` instruction cycles at a clock of cpu_hz (2 clocks per cycle), rounded up
// to the nanosecond; 0 when cpu_hz is 0; at most 2^62 - 1 ns (146 years), so that adding it to a
// time point cannot overflow.
std::chrono::nanoseconds cpu_time(std::uint64_t cycles, std::uint32_t cpu_hz);

// The arithmetic's name: its table's float format ("c3x", "ieee32", "double"), as --arith takes it.
const char* arith_name(Arith a);
std::optional<Arith> arith_from_name(std::string_view name);

}  // namespace vc33
