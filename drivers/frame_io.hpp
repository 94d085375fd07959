// C++ helpers over the C wire codec (dsp-bridge/wire/wire.h): encode a frame into bytes, and
// a stream decoder that turns received bytes into frames and counts what it had to throw away.
// The names of types, results and codes are the wire's own (wire_type_name, wire_result_name...).
// Pure: no I/O. Not thread-safe (one decoder per reading thread).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "wire_frames.hpp"

namespace drivers {

// COBS-encoded frame with its 0x00 delimiter (throws std::logic_error on a malformed header).
using dsp::wire::encode_frame;

struct DecodeEvent {
  int result;         // WIRE_OK or a WIRE_E_* code
  wire_frame* frame;  // valid until the next push; for WIRE_E_VERSION/LENGTH header fields are set
};

class FrameDecoder {
 public:
  FrameDecoder() { reset(); }
  void reset();

  // Feeds bytes; calls on_event(result, frame) for every frame that ended (good or broken).
  template <class F>
  void push(std::span<const std::uint8_t> bytes, F&& on_event) {
    for (const std::uint8_t b : bytes) {
      const int rc = wire_decoder_push(&dec_, b, &frame_);
      if (rc == WIRE_NEED_MORE) continue;
      if (rc == WIRE_OK) {
        ++frames_ok_;
      } else if (rc == WIRE_E_CRC) {
        ++crc_errors_;
      } else {
        ++framing_errors_;
      }
      on_event(rc, frame_);
    }
  }

  std::uint64_t frames_ok() const { return frames_ok_; }
  std::uint64_t crc_errors() const { return crc_errors_; }
  std::uint64_t framing_errors() const { return framing_errors_; }
  // Every broken frame is a resynchronisation at the next delimiter.
  std::uint64_t resyncs() const { return crc_errors_ + framing_errors_; }
  std::uint64_t bytes_dropped() const { return dec_.bytes_dropped + dropped_before_reset_; }

 private:
  wire_decoder dec_{};
  wire_frame frame_{};
  std::uint64_t frames_ok_ = 0, crc_errors_ = 0, framing_errors_ = 0, dropped_before_reset_ = 0;
};

}  // namespace drivers
