// Host-side C++ helpers over the C wire codec (wire.h); never part of the board build.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <vector>

extern "C" {
#include "wire.h"
}

namespace dsp::wire {

// The bytes of `frame` on the line: COBS and the 0x00 delimiter. Throws std::logic_error if a
// header field is out of range (frames the host builds are always well-formed).
inline std::vector<std::uint8_t> encode_frame(const wire_frame& frame) {
  std::vector<std::uint8_t> out(WIRE_MAX_ENCODED);
  const std::size_t n = wire_encode(&frame, out.data(), out.size());
  if (n == 0) throw std::logic_error("wire_encode: malformed frame");
  out.resize(n);
  return out;
}

}  // namespace dsp::wire
