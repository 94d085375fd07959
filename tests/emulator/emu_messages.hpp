// Request frames, the paper configuration and a deterministic gyro record for the emulator tests,
// in-process (test_board.cpp) and through the process (emu_harness.hpp).
#pragma once

#include <cstdint>
#include <cstring>
#include <vector>

#include <gtest/gtest.h>

extern "C" {
#include "c3x_float.h"
#include "fw_kf_ops.h"
#include "kf_core.h"
#include "wire.h"
}
#include "wire_frames.hpp"
#include "../common/paper_config.hpp"

namespace emu_test {

using Bytes = std::vector<std::uint8_t>;

inline wire_frame empty_request(unsigned type, unsigned seq) {
  wire_frame f{};
  EXPECT_EQ(wire_pack_empty(&f, type), WIRE_OK);
  f.version = WIRE_PROTOCOL_VERSION;
  f.seq = seq;
  return f;
}

// The paper's filter with R/Q = 100.
inline wire_configure paper_config() { return test_common::paper_configure(1.0e-8); }

// The filter core's configuration of a CONFIGURE: the firmware's own copy (generated from wire.h's
// field table).
inline kf_config to_kf(const wire_configure& w) {
  kf_config k{};
  fw_kf_config_from_wire(&w, &k);
  return k;
}

// A static gyro record: bias plus small deterministic noise (LCG), as C3x words.
inline std::vector<dsp_u32> gyro_words(std::size_t n, std::uint32_t seed = 12345) {
  std::vector<dsp_u32> out(n);
  std::uint32_t s = seed;
  for (auto& w : out) {
    s = s * 1664525u + 1013904223u;
    const double u = (static_cast<double>(s >> 8) / 16777216.0) - 0.5;
    w = c3x_from_double(2.4899 + 2.0e-3 * u);
  }
  return out;
}

inline wire_frame samples_frame(unsigned seq, dsp_u32 first_index, const dsp_u32* words, unsigned count) {
  wire_samples s{};
  s.first_index = first_index;
  s.count = count;
  std::memcpy(s.words, words, count * sizeof(dsp_u32));
  wire_frame f{};
  EXPECT_EQ(wire_pack_samples(&f, &s), WIRE_OK);
  f.version = WIRE_PROTOCOL_VERSION;
  f.seq = seq;
  return f;
}

inline wire_frame configure_frame(unsigned seq, const wire_configure& c) {
  wire_frame f{};
  EXPECT_EQ(wire_pack_configure(&f, &c), WIRE_OK);
  f.version = WIRE_PROTOCOL_VERSION;
  f.seq = seq;
  return f;
}

// The bytes of `f` on the line: COBS and the delimiter.
using dsp::wire::encode_frame;

}  // namespace emu_test
