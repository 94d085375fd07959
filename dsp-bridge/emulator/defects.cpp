#include "defects.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

extern "C" {
#include "c3x_float.h"
}

namespace vc33 {

namespace {

[[noreturn]] void bad(std::string_view spec, const std::string& what) {
  throw std::invalid_argument(fmt::format("--defect '{}': {}", spec, what));
}

double parse_number(std::string_view spec, std::string_view text, const char* param) {
  const std::string s(text);
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || errno == ERANGE || !std::isfinite(v)) {
    bad(spec, fmt::format("{} must be a finite number, got '{}'", param, s));
  }
  return v;
}

std::uint64_t parse_count(std::string_view spec, std::string_view text, const char* param) {
  std::uint64_t v = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || ptr != text.data() + text.size()) {
    bad(spec, fmt::format("{} must be a non-negative integer, got '{}'", param, text));
  }
  return v;
}

// The sample period the board's cycle budget is judged at: CONFIGURE's dt, else --sample-rate-hz.
double budget_period_s(dsp_u32 dt_word, double sample_rate_hz) {
  const double dt = c3x_to_double(dt_word);
  return dt > 0.0 ? dt : 1.0 / sample_rate_hz;
}

}  // namespace

const fw_filter_ops* core_ops(Arith a) {
  switch (a) {
    case Arith::c3x: return &fw_kf_ops_c3x;
    case Arith::ieee32: return &fw_kf_ops_f32;
    case Arith::dbl: return &fw_kf_ops_dbl;
  }
  throw std::invalid_argument("unknown arithmetic");
}

bool Defects::filter_path() const {
  return constant_output || stale || no_update || bitflip_bit.has_value() || ieee_as_c3x ||
         slow_factor > 0.0 || sporadic_rate > 0.0 || saturation_limit.has_value();
}

bool Defects::any() const { return filter_path() || reset_every != 0; }

std::string Defects::describe() const {
  std::vector<std::string> parts;
  if (saturation_limit) parts.push_back(fmt::format("saturating:{:g}", *saturation_limit));
  if (bitflip_bit) parts.push_back(fmt::format("coefficient-bitflip:{}", *bitflip_bit));
  if (ieee_as_c3x) parts.emplace_back("ieee-as-c3x");
  if (no_update) parts.emplace_back("no-update");
  if (constant_output) parts.emplace_back("constant-output");
  if (stale) parts.emplace_back("stale");
  if (sporadic_rate > 0.0) parts.push_back(fmt::format("sporadic:{:g} (seed {})", sporadic_rate, seed));
  if (slow_factor > 0.0) parts.push_back(fmt::format("slow:{:g}", slow_factor));
  if (reset_every != 0) parts.push_back(fmt::format("resetting:{}", reset_every));
  if (parts.empty()) return "none";
  return fmt::format("{}", fmt::join(parts, ", "));
}

void add_defect(Defects& d, std::string_view spec) {
  const auto colon = spec.find(':');
  const std::string_view name = spec.substr(0, colon);
  const std::optional<std::string_view> param =
      colon == std::string_view::npos ? std::nullopt : std::optional(spec.substr(colon + 1));
  auto no_param = [&] {
    if (param) bad(spec, fmt::format("{} takes no parameter", name));
  };
  auto once = [&](bool already) {
    if (already) bad(spec, fmt::format("{} given twice", name));
  };

  if (name == "constant-output") {
    no_param();
    once(d.constant_output);
    d.constant_output = true;
  } else if (name == "stale") {
    no_param();
    once(d.stale);
    d.stale = true;
  } else if (name == "no-update") {
    no_param();
    once(d.no_update);
    d.no_update = true;
  } else if (name == "ieee-as-c3x") {
    no_param();
    once(d.ieee_as_c3x);
    d.ieee_as_c3x = true;
  } else if (name == "coefficient-bitflip") {
    once(d.bitflip_bit.has_value());
    const std::uint64_t bit = param ? parse_count(spec, *param, "BIT") : kDefaultBitflipBit;
    if (bit > 22) bad(spec, fmt::format("BIT must be a C3x fraction bit, 0..22, got {}", bit));
    d.bitflip_bit = static_cast<unsigned>(bit);
  } else if (name == "slow") {
    once(d.slow_factor > 0.0);
    const double f = param ? parse_number(spec, *param, "FACTOR") : kDefaultSlowFactor;
    if (!(f > 0.0) || f > 1.0e6) bad(spec, fmt::format("FACTOR must be > 0 and <= 1e6, got {:g}", f));
    d.slow_factor = f;
  } else if (name == "resetting") {
    once(d.reset_every != 0);
    const std::uint64_t n = param ? parse_count(spec, *param, "N") : kDefaultResetEvery;
    if (n == 0 || n > 0xFFFFFFFFu) bad(spec, fmt::format("N must be 1..4294967295 samples, got {}", n));
    d.reset_every = n;
  } else if (name == "sporadic") {
    once(d.sporadic_rate > 0.0);
    const double r = param ? parse_number(spec, *param, "RATE") : kDefaultSporadicRate;
    if (!(r > 0.0) || r > 1.0) bad(spec, fmt::format("RATE must be a probability in (0, 1], got {:g}", r));
    d.sporadic_rate = r;
  } else if (name == "saturating") {
    once(d.saturation_limit.has_value());
    const double l = param ? parse_number(spec, *param, "LIMIT") : kDefaultSaturationLimit;
    if (!(l > 0.0) || l > 1.0e30) bad(spec, fmt::format("LIMIT must be > 0 (signal units), got {:g}", l));
    d.saturation_limit = l;
  } else {
    bad(spec, fmt::format("unknown defect '{}'; expected one of constant-output, stale, no-update, "
                          "coefficient-bitflip[:BIT], ieee-as-c3x, slow[:FACTOR], resetting[:N], "
                          "sporadic[:RATE], saturating[:LIMIT]",
                          name));
  }
}

std::string defect_help() {
  return fmt::format(
      "Defects (--defect NAME[:PARAM], repeatable or comma-separated; docs/emulator.md \"Defects\"),\n"
      "each a broken board the acceptance suite must reject, deterministic:\n"
      "  constant-output          every output is the configured bias word (a filter that never runs);\n"
      "                           caught by dc_gain / dynamics and conformance to the bit-exact model\n"
      "  stale                    each output one sample late: out[k] = correct out[k-1], out[0] = the\n"
      "                           bias word (the reset state's output); caught by conformance, group delay\n"
      "  no-update                prediction only: gain forced to 0, x(k|k) = T x(k-1|k-1), so the output\n"
      "                           is the de-trend mean m(k); caught by dc_gain / dynamics, conformance\n"
      "  coefficient-bitflip[:BIT] C3x fraction bit BIT (0..22, default {}) of phi1 flipped after\n"
      "                           CONFIGURE (RAM/bus fault); caught by conformance to the bit-exact model\n"
      "  ieee-as-c3x              computes in IEEE single but HELLO says C3x (mis-built firmware);\n"
      "                           cycles are the C3x model's; caught by conformance to the bit-exact model\n"
      "  slow[:FACTOR]            each sample stalls FACTOR (default {:g}) x the budget cpu_hz/2 x dt\n"
      "                           (dt of CONFIGURE, else 1/--sample-rate-hz) cycles on top of the\n"
      "                           filter's; caught by cycles per sample / budget fraction, and a paced\n"
      "                           run's overruns with --realtime\n"
      "  resetting[:N]            a spontaneous reset (like --reset-after-samples) every N (default {})\n"
      "                           samples since boot; caught by board resets\n"
      "  sporadic[:RATE]          an output off by 1..4 ulp with probability RATE (default {:g}), a pure\n"
      "                           function of --defect-seed and the sample index; caught by conformance\n"
      "  saturating[:LIMIT]       input stage clips samples to +-LIMIT (default {:g}) signal units (deg/s);\n"
      "                           caught by dc_gain / dynamics with rate signals beyond LIMIT\n"
      "Order when combined: saturating, coefficient-bitflip, ieee-as-c3x, no-update, constant-output,\n"
      "stale, sporadic, slow; resetting acts on the board.",
      kDefaultBitflipBit, kDefaultSlowFactor, kDefaultResetEvery, kDefaultSporadicRate,
      kDefaultSaturationLimit);
}

int sporadic_offset(std::uint64_t seed, double rate, std::uint32_t index) {
  // splitmix64's output function over seed + golden-gamma * (index + 1): every (seed, index) pair
  // gets an independent, reproducible 64-bit draw.
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (static_cast<std::uint64_t>(index) + 1u);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  const double u = static_cast<double>(z >> 11) * 0x1p-53;  // uniform in [0, 1)
  if (!(u < rate)) return 0;
  const int magnitude = 1 + static_cast<int>(z & 3u);
  return (z & 4u) != 0 ? -magnitude : magnitude;
}

std::uint32_t c3x_offset_ulps(std::uint32_t word, int ulps) {
  if ((word >> 24) == 0x80u) return word;  // exponent -128: zero has no ulp
  const std::int64_t f = word & 0x7FFFFFu;
  std::int64_t moved = f + ulps;
  if (moved < 0 || moved > 0x7FFFFF) moved = f - ulps;
  return (word & 0xFF800000u) | static_cast<std::uint32_t>(moved);
}

// ---------------------------------------------------------------------------------------------

DefectiveFilter::DefectiveFilter(Arith arith, const Defects& defects, std::uint32_t cpu_hz,
                                 double sample_rate_hz)
    : d_(defects),
      compute_(defects.ieee_as_c3x ? Arith::ieee32 : arith),
      inner_(core_ops(compute_)),
      reports_c3x_(defects.ieee_as_c3x || arith == Arith::c3x),
      cpu_hz_(cpu_hz),
      sample_rate_hz_(sample_rate_hz) {
  if (defects.ieee_as_c3x) shadow_ = &fw_kf_ops_c3x;
  ops_.float_format = defects.ieee_as_c3x ? static_cast<unsigned>(WIRE_FLOAT_C3X) : inner_->float_format;
  ops_.max_state = inner_->max_state;
  ops_.configure = &DefectiveFilter::op_configure;
  ops_.reset = &DefectiveFilter::op_reset;
  ops_.step_batch = &DefectiveFilter::op_step_batch;
  ops_.faults = &DefectiveFilter::op_faults;
  if (d_.saturation_limit) {
    limit_pos_word_ = c3x_from_double(*d_.saturation_limit);
    limit_neg_word_ = c3x_from_double(-*d_.saturation_limit);
  }
}

void DefectiveFilter::power_on() {
  storage_ = fw_kf_storage{};
  shadow_storage_ = fw_kf_storage{};
  bias_word_ = carry_word_ = C3X_WORD_ZERO;
  stall_per_sample_ = 0;
  index_ = 0;
}

long DefectiveFilter::op_configure(void* self, const wire_configure* cfg) {
  return static_cast<DefectiveFilter*>(self)->configure(*cfg);
}
void DefectiveFilter::op_reset(void* self) { static_cast<DefectiveFilter*>(self)->reset(); }
dsp_u32 DefectiveFilter::op_step_batch(void* self, const dsp_u32* in, dsp_u32* out, unsigned n) {
  return static_cast<DefectiveFilter*>(self)->step_batch(in, out, n);
}
dsp_u32 DefectiveFilter::op_faults(const void* self) {
  const auto* f = static_cast<const DefectiveFilter*>(self);
  return f->inner_->faults(&f->storage_);
}

long DefectiveFilter::configure(const wire_configure& cfg_in) {
  wire_configure cfg = cfg_in;
  if (d_.bitflip_bit) {
    // The core derives nothing else from phi1 at CONFIGURE, so corrupting the word it loads is
    // the same as the RAM cell flipping right after it was stored.
    cfg.phi_word[0] ^= (1u << *d_.bitflip_bit);
  }
  const long rc = inner_->configure(&storage_, &cfg);
  if (shadow_ != nullptr) shadow_->configure(&shadow_storage_, &cfg);
  bias_word_ = cfg.bias_word;
  if (d_.slow_factor > 0.0) {
    const double stall = std::ceil(d_.slow_factor * (static_cast<double>(cpu_hz_) / 2.0) *
                                   budget_period_s(cfg.dt_word, sample_rate_hz_));
    stall_per_sample_ = stall >= 4294967295.0 ? 0xFFFFFFFFu : static_cast<dsp_u32>(stall);
  }
  if (rc == 0 && d_.no_update) force_zero_gain();
  carry_word_ = bias_word_;
  index_ = 0;
  return rc;
}

void DefectiveFilter::reset() {
  inner_->reset(&storage_);
  if (shadow_ != nullptr) shadow_->reset(&shadow_storage_);
  if (d_.no_update) force_zero_gain();
  carry_word_ = bias_word_;
  index_ = 0;
}

// Through the state fields kf_core.h documents: with p_fixed set the core skips the covariance
// recursion and updates x = T x + K (u - Z T x) with the stored K, here 0.
void DefectiveFilter::force_zero_gain() {
  auto zero = [](auto& s, auto zero_value) {
    for (auto& k : s.k) k = zero_value;
    s.p_fixed = 1u;
  };
  switch (compute_) {
    case Arith::c3x: zero(storage_.c3x, static_cast<dsp_u32>(C3X_WORD_ZERO)); break;
    case Arith::ieee32: zero(storage_.f32, 0.0f); break;
    case Arith::dbl: zero(storage_.dbl, 0.0); break;
  }
  if (shadow_ != nullptr) zero(shadow_storage_.c3x, static_cast<dsp_u32>(C3X_WORD_ZERO));
}

dsp_u32 DefectiveFilter::step_batch(const dsp_u32* in, dsp_u32* out, unsigned n) {
  // 1. the input stage
  const dsp_u32* words = in;
  if (d_.saturation_limit) {
    const double limit = *d_.saturation_limit;
    for (unsigned i = 0; i < n; ++i) {
      const double v = c3x_to_double(in[i]);
      in_buf_[i] = v > limit ? limit_pos_word_ : v < -limit ? limit_neg_word_ : in[i];
    }
    words = in_buf_.data();
  }
  // 2. the filter (or none)
  std::uint64_t cycles = 0;
  if (d_.constant_output) {
    std::fill(out, out + n, bias_word_);
    cycles = reports_c3x_ ? static_cast<std::uint64_t>(KF_C3X_CYCLES_CALL) * n : 0u;
  } else {
    cycles = inner_->step_batch(&storage_, words, out, n);
    if (shadow_ != nullptr) cycles = shadow_->step_batch(&shadow_storage_, words, scratch_.data(), n);
  }
  // 3. the output path
  if (d_.stale) {
    for (unsigned i = 0; i < n; ++i) std::swap(out[i], carry_word_);
  }
  if (d_.sporadic_rate > 0.0) {
    for (unsigned i = 0; i < n; ++i) {
      const int ulps = sporadic_offset(d_.seed, d_.sporadic_rate, (index_ + i) & 0xFFFFFFFFu);
      if (ulps != 0) out[i] = c3x_offset_ulps(out[i], ulps);
    }
  }
  index_ = (index_ + n) & 0xFFFFFFFFu;
  // 4. the time it took
  cycles += static_cast<std::uint64_t>(stall_per_sample_) * n;
  return cycles > 0xFFFFFFFFu ? 0xFFFFFFFFu : static_cast<dsp_u32>(cycles);
}

}  // namespace vc33
