// Realistic board defects for vc33-emu --defect NAME[:PARAM] (docs/emulator.md, "Defects"): boards
// the acceptance suite must reject. Every defect is deterministic, so a test can predict the exact
// words such a board sends. The firmware (fw_main.c) and the filter core (kf_core.c) are not
// touched: the filter defects wrap the core's fw_filter_ops table (DefectiveFilter), the board
// defects (resetting) live in Board.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

extern "C" {
#include "fw_kf_ops.h"
#include "fw_main.h"
}

namespace vc33 {

enum class Arith { c3x, ieee32, dbl };

// The filter core's own fw_filter_ops table for an arithmetic (fw_kf_ops.h).
const fw_filter_ops* core_ops(Arith a);

// Defaults of the parameterised defects (documented in docs/emulator.md and --help).
inline constexpr unsigned kDefaultBitflipBit = 12;          // 2^-11 of phi1's leading bit
inline constexpr double kDefaultSlowFactor = 1.5;           // 150 % of the cycle budget
inline constexpr std::uint64_t kDefaultResetEvery = 2000;   // samples since boot (20 s at 100 Hz)
inline constexpr double kDefaultSporadicRate = 1.0e-4;      // outputs off by a few ulp
inline constexpr double kDefaultSaturationLimit = 5.0;      // +-5 deg/s input range

// The active defects of one board; all off by default (a good board).
struct Defects {
  bool constant_output = false;           // every output = the configured bias word
  bool stale = false;                     // out[k] = correct output of sample k-1; out[0] = bias
  bool no_update = false;                 // gain forced to 0: x(k|k) = T x(k-1|k-1)
  std::optional<unsigned> bitflip_bit;    // coefficient-bitflip: C3x fraction bit of phi1 (0..22)
  bool ieee_as_c3x = false;               // computes IEEE single, HELLO says C3x
  double slow_factor = 0.0;               // slow: stall of FACTOR x budget per sample; 0 = off
  std::uint64_t reset_every = 0;          // resetting: reset every N samples since boot; 0 = off
  double sporadic_rate = 0.0;             // sporadic: probability an output is off; 0 = off
  std::optional<double> saturation_limit; // saturating: input clipped to [-LIMIT, +LIMIT]
  std::uint64_t seed = 1;                 // --defect-seed (sporadic)

  bool any() const;
  // A defect of the filter path (everything but resetting): the core's ops table is wrapped.
  bool filter_path() const;
  // "stale, slow:1.5" (canonical names with their parameters), or "none".
  std::string describe() const;
};

// Adds one `NAME[:PARAM]` to `d`. Throws std::invalid_argument naming the spec, the defect and
// what was expected (unknown name, bad or out-of-range parameter, a parameter where none is
// taken, the same defect twice).
void add_defect(Defects& d, std::string_view spec);

// The --help text listing every defect: name, parameter and default, what it models.
std::string defect_help();

// The sporadic defect's decision for one output (docs/emulator.md gives the exact function so a
// test can reproduce it): the signed ulp offset (-4..-1, 1..4) for sample `index` (the protocol's
// sample index since CONFIGURE/RESET), or 0 when that output is left alone.
int sporadic_offset(std::uint64_t seed, double rate, std::uint32_t index);

// `word` moved by `ulps` units in the last place of its C3x fraction (same exponent; the offset's
// sign is reversed when the fraction would leave its range); a zero word (exponent -128) is
// returned unchanged.
std::uint32_t c3x_offset_ulps(std::uint32_t word, int ulps);

// The filter core seen through a defect: a fw_filter_ops table (pass ops() and filter() to
// fw_init) that forwards to the arithmetic's own table and adds the defects. With no filter-path
// defect it is an exact pass-through, but Board then uses the core's table directly.
class DefectiveFilter {
 public:
  DefectiveFilter(Arith arith, const Defects& defects, std::uint32_t cpu_hz, double sample_rate_hz);
  DefectiveFilter(const DefectiveFilter&) = delete;
  DefectiveFilter& operator=(const DefectiveFilter&) = delete;

  const fw_filter_ops* ops() const { return &ops_; }
  void* filter() { return this; }
  void power_on();  // RAM cleared: unconfigured, as the board's storage at boot

 private:
  static long op_configure(void* self, const wire_configure* cfg);
  static void op_reset(void* self);
  static dsp_u32 op_step_batch(void* self, const dsp_u32* in, dsp_u32* out, unsigned n);
  static dsp_u32 op_faults(const void* self);

  long configure(const wire_configure& cfg);
  void reset();
  dsp_u32 step_batch(const dsp_u32* in, dsp_u32* out, unsigned n);
  void force_zero_gain();  // no-update: K = 0, covariance recursion off

  Defects d_;
  Arith compute_;                   // the arithmetic the core runs in
  const fw_filter_ops* inner_;      // that arithmetic's table
  fw_kf_storage storage_{};
  const fw_filter_ops* shadow_ = nullptr;  // ieee-as-c3x: the C3x core, for FILTERED.cycles only
  fw_kf_storage shadow_storage_{};
  bool reports_c3x_;                // HELLO says C3x: cycles are modelled
  std::uint32_t cpu_hz_;
  double sample_rate_hz_;

  // per configuration
  dsp_u32 bias_word_ = 0x80000000u;
  dsp_u32 carry_word_ = 0x80000000u;  // stale: the output held back from the previous sample
  dsp_u32 stall_per_sample_ = 0;      // slow
  dsp_u32 index_ = 0;                 // protocol sample index of the next sample
  dsp_u32 limit_pos_word_ = 0, limit_neg_word_ = 0;
  std::array<dsp_u32, WIRE_MAX_SAMPLES> in_buf_{}, scratch_{};

  fw_filter_ops ops_{};
};

}  // namespace vc33
