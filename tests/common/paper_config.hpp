// The paper's filter as a CONFIGURE, written once for the tests and benchmarks that talk to a
// board (tests/emulator, tests/drivers, tests/lab, bench/drivers): the ARMA(2,1) model
// phi = (1.023, -0.042), theta = (-0.997) of rig/support/paper_figures.hpp, bias 2.4899 (Table 2),
// P(0) = 1, R = 1e-6, dt = 0.01 s, Q as the caller sets it (the R/Q ratio is what a test varies);
// every word a field does not use is the C3x zero.
#pragma once

extern "C" {
#include "c3x_float.h"
#include "wire.h"
}

namespace test_common {

inline wire_configure paper_configure(double q = 1e-7) {
  wire_configure c{};
  c.form = WIRE_FORM_PAPER;
  c.p = 2;
  c.q = 1;
  const dsp_u32 zero = c3x_from_double(0.0);
  for (auto& w : c.phi_word) w = zero;
  for (auto& w : c.theta_word) w = zero;
  for (auto& w : c.gain_word) w = zero;
  c.phi_word[0] = c3x_from_double(1.023);
  c.phi_word[1] = c3x_from_double(-0.042);
  c.theta_word[0] = c3x_from_double(-0.997);
  c.q_word = c3x_from_double(q);
  c.r_word = c3x_from_double(1.0e-6);
  c.p0_word = c3x_from_double(1.0);
  c.bias_word = c3x_from_double(2.4899);
  c.trend1_word = zero;
  c.trend2_word = zero;
  c.dt_word = c3x_from_double(0.01);
  return c;
}

}  // namespace test_common
