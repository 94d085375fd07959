// What the shipped acceptance set asks of a board, field by field: for every CONFIGURE field
// (enumerated from wire.h's table, so a new field needs an entry here) the acceptance scenario that
// sends it with a value other than the one a board could assume, and that the set sends it with
// more than one value (a board cannot learn it). Also: a run longer than 65536 samples (the sample
// index passes 2^15 and 2^16) and inputs within 5 % of the full scale a scenario states.
//
// The configurations are computed exactly as `rig run` computes them, by the pure phases (source,
// calibrate, plan) after draw_exam() with a few seeds: no board is needed to know what it is sent.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "c3x_float.h"
#include "drivers/board_types.hpp"
#include "rig/core/phases.hpp"
#include "rig/core/scenario.hpp"

namespace fs = std::filesystem;

namespace {

// The value a board could assume for a field without reading it: the published filter (paper
// form, p = 2, q = 1), 100 Hz (dt = 0.01 s), P0 = 1, and 0.0 for every other word.
std::uint64_t assumed(const std::string& field) {
  if (field == "form") return static_cast<std::uint64_t>(drivers::FilterForm::paper);
  if (field == "p") return 2;
  if (field == "q") return 1;
  if (field == "dt_word") return c3x_from_double(0.01);
  if (field == "p0_word") return c3x_from_double(1.0);
  return c3x_from_double(0.0);
}

// Every field of CONFIGURE by name ("phi_word[2]"), from the wire table.
std::vector<std::pair<std::string, std::uint64_t>> fields_of(const drivers::FilterConfig& c) {
  std::vector<std::pair<std::string, std::uint64_t>> out;
#define FIELD_(name, kind) out.emplace_back(#name, static_cast<std::uint64_t>(c.name));
#define ARRAY_(name, kind, n) \
  for (std::size_t i = 0; i < (n); ++i) out.emplace_back(fmt::format("{}[{}]", #name, i), static_cast<std::uint64_t>(c.name[i]));
  WIRE_CONFIGURE_FIELDS(FIELD_, ARRAY_)
#undef FIELD_
#undef ARRAY_
  return out;
}

// field -> the scenario of scenarios/acceptance/ that must send it with a value a board cannot assume.
const std::map<std::string, std::string> kExercisedBy = {
    {"form", "order4-arma"},           {"p", "order4-arma"},             {"q", "order4-arma"},
    {"phi_word[0]", "filter-100hz"},   {"phi_word[1]", "filter-100hz"},  {"phi_word[2]", "order4-paper"},
    {"phi_word[3]", "order4-paper"},   {"theta_word[0]", "order4-arma"}, {"theta_word[1]", "order4-arma"},
    {"theta_word[2]", "order4-arma"},  {"q_word", "filter-100hz"},       {"r_word", "filter-100hz"},
    {"p0_word", "filter-100hz"},       {"gain_word[0]", "order4-steady"}, {"gain_word[1]", "order4-steady"},
    {"gain_word[2]", "order4-steady"}, {"gain_word[3]", "order4-steady"}, {"bias_word", "filter-100hz"},
    {"trend1_word", "filter-100hz"},   {"trend2_word", "order4-arma"},   {"dt_word", "paced-1khz"},
};

// The words a form reads (kf_core.c): theta only ARMA, the gain words only STEADY, P0 not STEADY.
// A scenario exercises a field only in a form that reads it.
bool form_reads(const std::string& field, std::uint64_t form) {
  const auto f = static_cast<drivers::FilterForm>(form);
  if (field.rfind("theta_word", 0) == 0) return f == drivers::FilterForm::arma;
  if (field.rfind("gain_word", 0) == 0) return f == drivers::FilterForm::steady;
  if (field == "p0_word") return f != drivers::FilterForm::steady;
  return true;
}

struct Sent {
  std::map<std::string, std::set<std::uint64_t>> values;  // field -> values over the draws
  std::size_t samples = 0;
  double max_abs_input = 0;
  std::optional<double> full_scale;
};

std::map<std::string, Sent> what_the_set_sends() {
  std::map<std::string, Sent> out;
  for (const auto& e : fs::directory_iterator(fs::path(RIG_SOURCE_DIR) / "scenarios/acceptance")) {
    if (e.path().extension() != ".toml") continue;
    const rig::core::Scenario loaded = rig::core::load_scenario(e.path());
    Sent& sent = out[loaded.name];
    sent.full_scale = loaded.board.full_scale;
    for (std::uint64_t seed = 1; seed <= 6; ++seed) {
      rig::core::Scenario sc = loaded;
      rig::core::draw_exam(sc, seed);
      const rig::core::SourceRecord src = rig::core::source_phase(sc);
      const rig::core::Calibration cal = rig::core::calibrate_phase(sc, src);
      const rig::core::Plan plan = rig::core::plan_phase(sc, src, cal);
      for (const auto& [field, value] : fields_of(drivers::filter_config(plan.design.config))) sent.values[field].insert(value);
      sent.samples = std::max(sent.samples, plan.input_words.size());
      for (double x : src.measured) sent.max_abs_input = std::max(sent.max_abs_input, std::abs(x));
    }
  }
  return out;
}

}  // namespace

TEST(ExamCoverage, EveryConfigureFieldIsSentWithAValueABoardCannotAssume) {
  const auto sent = what_the_set_sends();
  ASSERT_EQ(sent.size(), 6u);
  std::set<std::string> all_fields;
  for (const auto& [field, v] : fields_of(drivers::FilterConfig{})) {
    all_fields.insert(field);
    const auto row = kExercisedBy.find(field);
    ASSERT_NE(row, kExercisedBy.end()) << "CONFIGURE field " << field << " has no acceptance scenario that exercises it";
    ASSERT_TRUE(sent.count(row->second)) << row->second;
    const auto& values = sent.at(row->second).values.at(field);
    bool unassumable = false;
    for (std::uint64_t x : values) unassumable |= x != assumed(field);
    for (std::uint64_t form : sent.at(row->second).values.at("form"))
      EXPECT_TRUE(form_reads(field, form)) << field << ": " << row->second << " sends it in a form that does not read it";
    EXPECT_TRUE(unassumable) << field << ": " << row->second << " only ever sends the value a board could assume, 0x"
                             << std::hex << assumed(field);
    // And the set as a whole sends it with more than one value.
    std::set<std::uint64_t> across;
    for (const auto& [name, s] : sent) across.insert(s.values.at(field).begin(), s.values.at(field).end());
    EXPECT_GE(across.size(), 2u) << field << " takes one value in every run of the set: a board can learn it";
  }
  for (const auto& [field, scenario] : kExercisedBy) EXPECT_TRUE(all_fields.count(field)) << "no CONFIGURE field " << field;
  // Every run of the set sends every form.
  std::set<std::uint64_t> forms;
  for (const auto& [name, s] : sent) forms.insert(s.values.at("form").begin(), s.values.at("form").end());
  EXPECT_EQ(forms.size(), 3u);
}

TEST(ExamCoverage, ALongRunAndInputsNearTheFullScale) {
  const auto sent = what_the_set_sends();
  std::size_t longest = 0;
  bool near_full_scale = false;
  for (const auto& [name, s] : sent) {
    longest = std::max(longest, s.samples);
    if (s.full_scale) {
      EXPECT_LE(s.max_abs_input, *s.full_scale) << name;
      near_full_scale |= s.max_abs_input >= 0.95 * *s.full_scale;
    }
  }
  EXPECT_GT(longest, 65536u);  // the sample index passes 2^15 and 2^16: a 16-bit counter wraps inside the run
  EXPECT_TRUE(near_full_scale) << "no acceptance scenario drives its input within 5 % of a stated full scale";
}
