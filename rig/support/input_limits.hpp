// Caps on what one command reads, so a hostile or mistaken input is refused with a message
// instead of growing without bound (documented in docs/performance.md, "Limits"):
//   - a record file (CSV or raw f32/f64) is a regular file of at most kMaxRecordFileBytes:
//     a device (/dev/zero), a FIFO or a socket has no size to check and is refused;
//   - a run has at most kMaxRunSamples samples (synthesized, or replayed after offset/samples),
//     which `rig scenario check` applies too;
//   - a scenario or model file is at most kMaxTextFileBytes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace rig {

inline constexpr std::uint64_t kMaxRecordFileBytes = 1ull << 30;    // 1 GiB: ~40 million CSV rows
inline constexpr std::size_t kMaxRecordSamples = 50'000'000;        // rows or raw samples in a record
inline constexpr std::size_t kMaxRunSamples = 20'000'000;           // 55.6 h at 100 Hz
inline constexpr std::uint64_t kMaxTextFileBytes = 16ull << 20;     // scenario and model files: 16 MiB

// Throws rig::InputError naming `path` unless it is a readable regular file of at most `max_bytes`
// (symlinks followed); `what` names the limit ("record file"). Returns its size.
std::uint64_t check_input_file(const std::string& path, std::uint64_t max_bytes, const std::string& what);

}  // namespace rig
