// `rig synth`: a synthetic drift record from the paper's model or a model file, reproducible from
// its seed on every platform (docs/synthesis.md).
#include <cstdio>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

#include "rig/analysis/model_file.hpp"
#include "rig/analysis/record_io.hpp"
#include "rig/analysis/synth.hpp"
#include "rig/cli/command.hpp"
#include "rig/cli/flag_checks.hpp"
#include "rig/support/checked_number.hpp"
#include "rig/support/errors.hpp"
#include "rig/support/input_limits.hpp"
#include "rig/support/output_file.hpp"

// Named per command so the commands compile as one unity source (rig/cli/CMakeLists.txt).
namespace rig_cmd_synth {
namespace {

struct Opts {
  std::string model = "paper";
  std::size_t samples = 0;
  std::uint64_t seed = 1;
  std::optional<double> rate_hz, bias, trend, trend2;
  double noise_sigma = 0.0;
  std::optional<std::size_t> burn_in;
  std::string format = "csv";
  std::string out;
};

// Every number checked for what it becomes: no NaN, infinity or value the generator cannot use.
void check_numbers(const Opts& o, const rig::analysis::SynthSpec& spec) {
  rig::checked_positive(spec.rate_hz, {"--rate", {}, ""});
  rig::checked_finite(spec.bias, {"--bias", {}, ""});
  rig::checked_finite(spec.trend_per_s, {"--trend", {}, ""});
  rig::checked_finite(spec.trend2_per_s2, {"--trend2", {}, ""});
  rig::checked_finite(spec.noise_sigma, {"--noise", {}, ""}, 0.0);
  if (o.samples == 0 || o.samples > rig::kMaxRecordSamples)
    throw rig::InputError("--samples", fmt::format("must be 1 to {}, got {}", rig::kMaxRecordSamples, o.samples));
  if (o.burn_in && *o.burn_in > rig::kMaxRecordSamples)
    throw rig::InputError("--burn-in", fmt::format("must be 0 to {}, got {}", rig::kMaxRecordSamples, *o.burn_in));
}

int run(const Opts& o) {
  using namespace rig::analysis;
  rig::OutputCheck().input("--model", o.model == "paper" ? std::string() : o.model).output("--out", o.out).verify();
  DriftModel model = o.model == "paper" ? paper_model() : read_model_file(o.model);
  SynthSpec spec;
  spec.ar = model.ar;
  spec.ma = model.ma;
  spec.sigma2 = model.sigma2;
  spec.bias = o.bias.value_or(model.bias);
  spec.trend_per_s = o.trend.value_or(model.trend_per_s);
  spec.trend2_per_s2 = o.trend2.value_or(model.trend2_per_s2);
  spec.noise_sigma = o.noise_sigma;
  spec.rate_hz = o.rate_hz.value_or(model.rate_hz);
  spec.burn_in = o.burn_in;
  check_numbers(o, spec);
  const RecordFormat format = parse_record_format(o.format, "--format");

  std::vector<double> x;
  try {
    x = synthesize(spec, o.samples, o.seed);
  } catch (const std::invalid_argument& e) {
    throw rig::InputError(o.model, e.what());
  }

  if (format == RecordFormat::kF32 || format == RecordFormat::kF64) {
    if (o.out == "-") throw rig::InputError("--out", "raw f32/f64 output needs a file, not stdout");
    rig::AtomicOutput out("--out", o.out);
    write_raw_record(out.temp_path(), x, format);
    out.commit();
  } else {
    // Shortest round-trip decimal ({}): reading the file back gives the same doubles.
    std::string text = "time_s,rate\n";
    text.reserve(x.size() * 32);
    for (std::size_t k = 0; k < x.size(); ++k)
      fmt::format_to(std::back_inserter(text), "{},{}\n", static_cast<double>(k) / spec.rate_hz, x[k]);
    if (o.out == "-") {
      std::fwrite(text.data(), 1, text.size(), stdout);
      return rig::kExitOk;
    }
    rig::write_output_file("--out", o.out, text);
  }
  fmt::print(stderr, "rig synth: {} samples of {} at {} Hz, seed {} -> {}\n", x.size(),
             o.model == "paper" ? "the paper's ARMA(2,1)" : model.name + " (" + o.model + ")", spec.rate_hz,
             o.seed, o.out);
  return rig::kExitOk;
}

const bool registered = rig::cli::register_command(
    {10, "synth", "Synthesize a drift record from an ARMA model (reproducible from its seed)",
     [](CLI::App& sub) -> rig::cli::Runner {
       auto o = std::make_shared<Opts>();
       sub.add_option("--model", o->model, "'paper' (ARMA(2,1) of the paper) or a model TOML file")
           ->capture_default_str();
       sub.add_option("--samples", o->samples, "number of samples")->required()->check(rig::cli::integer_in<std::size_t>(1));
       sub.add_option("--seed", o->seed, "generator seed (same seed, same samples everywhere)")
           ->capture_default_str()
           ->check(rig::cli::integer_in<std::uint64_t>());
       sub.add_option("--rate", o->rate_hz, "sample rate, Hz (default: the model's rate_hz)")->check(rig::cli::positive_finite());
       sub.add_option("--bias", o->bias, "constant bias, units (default: the model's)")->check(rig::cli::finite_in());
       sub.add_option("--trend", o->trend, "linear trend, units/s (default: the model's)")->check(rig::cli::finite_in());
       sub.add_option("--trend2", o->trend2, "quadratic trend, units/s^2 (default: the model's)")->check(rig::cli::finite_in());
       sub.add_option("--noise", o->noise_sigma, "standard deviation of added white noise, units")
           ->capture_default_str()
           ->check(rig::cli::finite_in(0.0));
       sub.add_option("--burn-in", o->burn_in, "discarded start-up steps (default: from the AR roots)")
           ->check(rig::cli::integer_in<std::size_t>(0));
       sub.add_option("--format", o->format, "csv (header time_s,rate), f32 or f64 (raw little-endian values)")
           ->capture_default_str();
       sub.add_option("--out", o->out, "output file ('-': stdout, CSV only)")->required();
       return [o] { return run(*o); };
     }});

}  // namespace
}  // namespace rig_cmd_synth
