// The published figures of the method's paper (Ma Xing et al. 2007; digest in
// /work/shared/reference/paper-notes.md), written once: the synthesizer's and the model file's
// ARMA(2,1), `rig analyze`'s Table 1 comparison, the console's and the report's Table 2.
// Constants only; what the rig derives from them (e.g. synth.hpp's kPaperSigma2) stays beside
// the code that derives it.
#pragma once

#include <array>

namespace rig::paper {

// The paper's ARMA(2,1) drift model: phi = (1.023, -0.042), theta = (-0.997); the bias is Table 2's
// mean.
inline constexpr std::array<double, 2> kAr = {1.023, -0.042};
inline constexpr std::array<double, 1> kMa = {-0.997};

// Table 1: the original series' variance and the ARMA(2,1) residual variance.
inline constexpr double kTable1SeriesVariance = 4.3452e-7;
inline constexpr double kTable1ResidualVariance = 1.1516e-8;

// Table 2: original and filtered mean, covariance and variance.
struct Table2 {
  static constexpr double kRawMean = 2.4899, kRawCovariance = 3.2716e-7, kRawVariance = 6.6358e-4;
  static constexpr double kFilteredMean = 2.4899, kFilteredCovariance = 1.6352e-9, kFilteredVariance = 3.6743e-5;
};

inline constexpr double kBias = Table2::kRawMean;

}  // namespace rig::paper
