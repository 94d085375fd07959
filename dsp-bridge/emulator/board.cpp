#include "board.hpp"

#include <algorithm>
#include <stdexcept>

namespace vc33 {

const char* arith_name(Arith a) { return wire_float_format_name(core_ops(a)->float_format); }

std::optional<Arith> arith_from_name(std::string_view name) {
  for (const Arith a : {Arith::c3x, Arith::ieee32, Arith::dbl})
    if (name == arith_name(a)) return a;
  return std::nullopt;
}

Board::Board(BoardOptions options, std::shared_ptr<spdlog::logger> log)
    : opt_(std::move(options)), log_(std::move(log)), ops_(core_ops(opt_.arith)) {
  if (opt_.defects.filter_path()) {
    // a good board runs the core's own table; only a defective one goes through the wrapper
    defective_ = std::make_unique<DefectiveFilter>(opt_.arith, opt_.defects, opt_.cpu_hz,
                                                   opt_.sample_rate_hz);
    ops_ = defective_->ops();
  }
  hal_.ctx = this;
  hal_.uart_read = nullptr;  // the link feeds receive() directly
  hal_.uart_write = &Board::hal_write;
  hal_.read_cycles = nullptr;  // FILTERED.cycles = the filter core's modelled count
  hal_.trace = &Board::hal_trace;
  out_.reserve(1 << 20);
}

void Board::power_on() {
  boot();
  // the boot output leaves once the CPU is free (at once, at the first power-on)
  if (opt_.realtime) releases_.push_back({out_end(), cpu_free_at_});
}

void Board::boot() {
  out_.insert(out_.end(), opt_.boot_banner.begin(), opt_.boot_banner.end());
  fw_board_info info{};
  info.board_id = opt_.board_id;
  info.fw_version = opt_.fw_version;
  info.boot_count = opt_.boot_count;
  info.cpu_hz = opt_.cpu_hz;
  ++boots_;
  if (defective_) {
    defective_->power_on();
    fw_init(&fw_, &hal_, ops_, defective_->filter(), &info);
  } else {
    filter_ = fw_kf_storage{};
    fw_init(&fw_, &hal_, ops_, &filter_, &info);
  }
}

void Board::reboot(const char* why) {
  const Totals t = totals();
  prev_ = t;
  opt_.boot_count = fw_.info.boot_count + 1;
  log_->info("simulated board reset ({}) after {} samples since boot: rebooting with boot_count {}",
             why, fw_.samples_filtered, opt_.boot_count);
  boot();
}

Board::Totals Board::totals() const {
  Totals t = prev_;
  t.samples += fw_.samples_filtered;
  t.cycles += (static_cast<std::uint64_t>(fw_.cycles_total_hi) << 32) | fw_.cycles_total_lo;
  t.crc_errors += fw_.dec.crc_errors;
  t.framing_errors += fw_.dec.framing_errors;
  t.naks += fw_.naks;
  t.replays += fw_.replays;
  t.errors_sent += fw_.errors_sent;
  return t;
}

BoardEvent Board::receive(std::span<const std::uint8_t> bytes, Clock::time_point arrival) {
  if (opt_.realtime) {
    arrival = std::max(arrival, last_arrival_);
    last_arrival_ = arrival;
  }
  BoardEvent event = BoardEvent::none;
  std::size_t at = 0;
  while (at < bytes.size() && event == BoardEvent::none) {
    const std::size_t out_before = out_.size();
    const std::uint64_t frames_before = frames_in_;
    const std::uint64_t cycles_before = opt_.realtime ? totals().cycles : 0;
    at += fw_rx(&fw_, bytes.data() + at, bytes.size() - at);
    if (frames_in_ != frames_before) event = after_frame(out_before);
    if (opt_.realtime) account_cpu(arrival, totals().cycles - cycles_before);
  }
  return event;
}

// The simulated faults between frames (fw_rx stops after each one).
BoardEvent Board::after_frame(std::size_t out_before) {
  cycles_max_per_sample_ = std::max(cycles_max_per_sample_, fw_.cycles_max_per_sample);
  if (opt_.die_after_samples != 0 && samples_total() >= opt_.die_after_samples) {
    out_.resize(out_before);  // the board died while filtering: that reply never left
    log_->warn("simulated board death after {} samples (--die-after-samples)", samples_total());
    return BoardEvent::died;
  }
  const bool once = opt_.reset_after_samples != 0 && !reset_done_ &&
                    fw_.samples_filtered >= opt_.reset_after_samples;
  const bool recurring = opt_.defects.reset_every != 0 && fw_.samples_filtered >= opt_.defects.reset_every;
  if (once || recurring) {
    out_.resize(out_before);  // reset mid-batch: the reply is lost, then the boot output
    if (once) reset_done_ = true;
    reboot(once ? "--reset-after-samples" : "defect resetting");
    return BoardEvent::none;
  }
  if (opt_.exit_after_frames != 0 && frames_in_ >= opt_.exit_after_frames) {
    log_->info("exiting after {} frames received (--exit-after-frames)", frames_in_);
    return BoardEvent::exit_requested;
  }
  return BoardEvent::none;
}

std::chrono::nanoseconds cpu_time(std::uint64_t cycles, std::uint32_t cpu_hz) {
  if (cpu_hz == 0) return std::chrono::nanoseconds(0);
  // ceil(cycles * 2e9 / cpu_hz) without overflow: whole seconds' worth of cycles, then the rest
  // (rest < cpu_hz < 2^32, so rest * 2e9 < 2^63)
  constexpr std::uint64_t kNsPerCycleNum = 2'000'000'000u;  // 2 clocks per cycle, 1e9 ns per s
  const std::uint64_t whole = cycles / cpu_hz, rest = cycles % cpu_hz;
  const std::uint64_t ns = whole * kNsPerCycleNum + (rest * kNsPerCycleNum + cpu_hz - 1) / cpu_hz;
  return std::chrono::nanoseconds(static_cast<std::int64_t>(std::min<std::uint64_t>(ns, INT64_MAX / 2)));
}

// Realtime: the CPU takes the request when it arrived and the previous one is done, spends the
// modelled cycles on it (cpu_hz / 2 instruction cycles per second), and what it wrote leaves then.
void Board::account_cpu(Clock::time_point arrival, std::uint64_t cycles) {
  const Clock::time_point start = std::max(arrival, cpu_free_at_);
  worst_queue_s_ = std::max(worst_queue_s_, std::chrono::duration<double>(start - arrival).count());
  const std::chrono::nanoseconds busy = cpu_time(cycles, opt_.cpu_hz);
  cpu_busy_s_ += std::chrono::duration<double>(busy).count();
  cpu_free_at_ = start + busy;
  const std::uint64_t covered = releases_.empty() ? out_base_ + out_taken_ : releases_.back().end;
  if (out_end() > covered) releases_.push_back({out_end(), cpu_free_at_});
}

std::span<const std::uint8_t> Board::pending_output(Clock::time_point now) const {
  if (!opt_.realtime) return {out_.data() + out_taken_, out_.size() - out_taken_};
  std::uint64_t ready = out_base_ + out_taken_;
  for (const Release& r : releases_) {
    if (r.at > now) break;
    ready = std::max(ready, r.end);
  }
  return {out_.data() + out_taken_, static_cast<std::size_t>(ready - out_base_) - out_taken_};
}

std::optional<Board::Clock::time_point> Board::next_output_after(Clock::time_point now) const {
  for (const Release& r : releases_) {
    if (r.at > now) return r.at;
  }
  return std::nullopt;
}

void Board::take_output(std::size_t n) {
  out_taken_ += n;
  while (!releases_.empty() && releases_.front().end <= out_base_ + out_taken_) releases_.pop_front();
  if (out_taken_ == out_.size()) {
    out_base_ += out_.size();
    out_.clear();
    out_taken_ = 0;
  } else if (out_taken_ > (1u << 16) && out_taken_ > out_.size() / 2) {
    out_.erase(out_.begin(), out_.begin() + static_cast<std::ptrdiff_t>(out_taken_));
    out_base_ += out_taken_;
    out_taken_ = 0;
  }
}

void Board::discard_output() {
  out_base_ += out_.size();
  out_.clear();
  out_taken_ = 0;
  releases_.clear();
}

void Board::hal_write(void* ctx, const dsp_u8* bytes, std::size_t n) {
  auto* self = static_cast<Board*>(ctx);
  self->out_.insert(self->out_.end(), bytes, bytes + n);
}

void Board::hal_trace(void* ctx, int event, const wire_frame* frame, long detail) {
  auto* self = static_cast<Board*>(ctx);
  auto& log = *self->log_;
  switch (event) {
    case FW_TRACE_RX_FRAME:
      ++self->frames_in_;
      if (log.should_log(spdlog::level::trace)) {
        log.trace("rx {} seq {} len {}", wire_type_name(frame->type), frame->seq, frame->len);
      }
      break;
    case FW_TRACE_RX_BROKEN:
      log.warn("rx broken frame ({}), dropped", wire_result_name(static_cast<int>(detail)));
      break;
    case FW_TRACE_TX_FRAME:
      ++self->frames_out_;
      if (frame->type == WIRE_ERROR) {
        wire_error e{};
        if (wire_unpack_error(frame, &e) == WIRE_OK) {
          log.info("tx ERROR {} detail {:#x} seq {}", wire_error_name(e.code), e.detail, frame->seq);
        }
      } else if (frame->type == WIRE_NAK) {
        wire_nak k{};
        if (wire_unpack_nak(frame, &k) == WIRE_OK && log.should_log(spdlog::level::debug)) {
          log.debug("tx NAK {} expected_index {} seq {}", wire_nak_name(k.reason), k.expected_index, frame->seq);
        }
      } else if (log.should_log(spdlog::level::trace)) {
        log.trace("tx {} seq {} len {}", wire_type_name(frame->type), frame->seq, frame->len);
      }
      break;
    case FW_TRACE_BOOT:
      log.info("board boot: boot_count {}, arithmetic {}, board_id {}{}", detail,
               arith_name(self->opt_.arith), self->opt_.board_id,
               self->opt_.defects.any() ? ", DEFECTIVE: " + self->opt_.defects.describe() : std::string());
      break;
    case FW_TRACE_FAULT:
      log.warn("numeric fault latched: flags {:#x}", detail);
      break;
    default:
      break;
  }
}

void Board::log_stats() const {
  const Totals t = totals();
  log_->info("stats: boots {}, frames in {}, frames out {}, samples {}, crc errors {}, "
             "framing errors {}, NAKs {}, replays {}, ERRORs sent {}",
             boots_, frames_in_, frames_out_, t.samples, t.crc_errors, t.framing_errors, t.naks,
             t.replays, t.errors_sent);
  if (t.samples == 0) {
    log_->info("cycles: no samples filtered");
    return;
  }
  if (opt_.realtime) {
    log_->info("realtime: {:.6f} s of modelled CPU time; longest wait for the CPU {:.6f} s", cpu_busy_s_,
               worst_queue_s_);
  }
  if (opt_.arith != Arith::c3x && !opt_.defects.ieee_as_c3x && opt_.defects.slow_factor == 0.0) {
    log_->info("cycles: not modelled in {} arithmetic (use --arith c3x)", arith_name(opt_.arith));
    return;
  }
  // FILTERED.cycles are C3x instruction cycles (kf's model); the C3x needs 2 clocks per cycle
  const double per_sample = static_cast<double>(t.cycles) / static_cast<double>(t.samples);
  const double cycles_per_s = static_cast<double>(opt_.cpu_hz) / 2.0;
  const double budget = cycles_per_s / opt_.sample_rate_hz;
  log_->info("cycles: {:.1f} modelled C3x instruction cycles/sample (worst batch {}/sample) = "
             "{:.4f}% of the budget of {:.0f} cycles/sample at {} Hz ({:.0f} MIPS at {} Hz clock)",
             per_sample, cycles_max_per_sample_, 100.0 * per_sample / budget, budget,
             opt_.sample_rate_hz, cycles_per_s / 1e6, opt_.cpu_hz);
}

}  // namespace vc33
