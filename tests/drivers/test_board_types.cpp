// The drivers' typed board vocabulary (drivers/board_types.hpp): names and parsers from the
// wire's tables, the configuration copied by field name (the filter core's kf_config -> the
// drivers' FilterConfig -> wire_configure), packed to docs/protocol.md's CONFIGURE vector byte
// for byte; and the one list of port forms, which docs/link.md must show.
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "drivers/board_types.hpp"
#include "drivers/open_transport.hpp"

extern "C" {
#include "kf_core.h"
}

using namespace drivers;

TEST(BoardTypes, NamesAndParsersAreTheTables) {
  EXPECT_EQ(name(FilterForm::paper), "paper");
  EXPECT_EQ(name(FilterForm::steady), "steady");
  EXPECT_EQ(name(FloatFormat::float64), "double");
  EXPECT_EQ(name(BoardState::ready), "READY");
  EXPECT_EQ(name(static_cast<FilterForm>(9)), "unknown");
  EXPECT_EQ(to_string(FloatFormat::ieee32), "ieee32");
  EXPECT_EQ(to_string(static_cast<FloatFormat>(7)), "unknown(7)");
  EXPECT_EQ(filter_form_from_name("arma"), FilterForm::arma);
  EXPECT_EQ(filter_form_from_name("Paper"), std::nullopt);
  EXPECT_EQ(filter_form_from_name("unknown"), std::nullopt);
  EXPECT_EQ(float_format_from_name("double"), FloatFormat::float64);
  EXPECT_EQ(filter_form_names(), "\"paper\", \"arma\" or \"steady\"");
  ASSERT_EQ(filter_forms().size(), 3u);
  EXPECT_EQ(float_formats().size(), 3u);
  // the values on the wire (docs/protocol.md 5.1, 5.2, 5.9)
  EXPECT_EQ(static_cast<unsigned>(FilterForm::paper), 1u);
  EXPECT_EQ(static_cast<unsigned>(FilterForm::steady), 3u);
  EXPECT_EQ(static_cast<unsigned>(FloatFormat::c3x), 1u);
  EXPECT_EQ(static_cast<unsigned>(BoardState::fault), 2u);
  EXPECT_EQ(kMaxBatchSamples, 128u);
  EXPECT_EQ(kReplyCacheDepth, 16u);
}

// configure-paper of docs/protocol.md section 9: its fields as the filter core holds them, copied
// by name to a FilterConfig and to the wire struct, pack to the vector's 75-byte payload.
TEST(BoardTypes, ConfigCopiedByNamePacksToTheDocumentedBytes) {
  kf_config k{};
  k.form = KF_FORM_PAPER;
  k.p = 2;
  k.q = 1;
  const dsp_u32 phi[4] = {0x0002F1AA, 0xFBD3F7CF, 0x80000000, 0x80000000};
  const dsp_u32 theta[3] = {0xFF80C49C, 0x80000000, 0x80000000};
  for (int i = 0; i < 4; ++i) k.phi_word[i] = phi[i], k.gain_word[i] = 0x80000000;
  for (int i = 0; i < 3; ++i) k.theta_word[i] = theta[i];
  k.q_word = 0xE545D7E7;
  k.r_word = 0xE8774DE1;
  k.p0_word = 0x00000000;
  k.bias_word = 0x011F5A86;
  k.trend1_word = 0x80000000;
  k.trend2_word = 0x80000000;
  k.dt_word = 0xF923D70A;

  const FilterConfig c = filter_config(k);
  EXPECT_EQ(c.form, FilterForm::paper);
  EXPECT_EQ(c.phi_word[1], 0xFBD3F7CFu);
  EXPECT_EQ(c.dt_word, 0xF923D70Au);
  const wire_configure w = copy_configure_fields<wire_configure>(c);
  wire_frame f{};
  ASSERT_EQ(wire_pack_configure(&f, &w), WIRE_OK);
  const std::uint8_t documented[75] = {
      0x01, 0x02, 0x01, 0xaa, 0xf1, 0x02, 0x00, 0xcf, 0xf7, 0xd3, 0xfb, 0x00, 0x00, 0x00, 0x80, 0x00, 0x00, 0x00, 0x80,
      0x9c, 0xc4, 0x80, 0xff, 0x00, 0x00, 0x00, 0x80, 0x00, 0x00, 0x00, 0x80, 0xe7, 0xd7, 0x45, 0xe5, 0xe1, 0x4d, 0x77,
      0xe8, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x80, 0x00, 0x00, 0x00, 0x80, 0x00, 0x00, 0x00, 0x80, 0x00, 0x00,
      0x00, 0x80, 0x86, 0x5a, 0x1f, 0x01, 0x00, 0x00, 0x00, 0x80, 0x00, 0x00, 0x00, 0x80, 0x0a, 0xd7, 0x23, 0xf9};
  ASSERT_EQ(f.len, sizeof documented);
  for (std::size_t i = 0; i < sizeof documented; ++i) EXPECT_EQ(f.payload[i], documented[i]) << "byte " << i;

  // and back: unpacked, copied to the C++ type, every field as sent
  wire_configure back{};
  ASSERT_EQ(wire_unpack_configure(&f, &back), WIRE_OK);
  const FilterConfig again = copy_configure_fields<FilterConfig>(back);
  EXPECT_EQ(again.form, c.form);
  EXPECT_EQ(again.phi_word, c.phi_word);
  EXPECT_EQ(again.theta_word, c.theta_word);
  EXPECT_EQ(again.gain_word, c.gain_word);
  EXPECT_EQ(again.bias_word, c.bias_word);
}

TEST(BoardTypes, HelloAndStatusCopyEveryField) {
  wire_hello h{0xC033, 0x00010002, 1, WIRE_FLOAT_IEEE32, 128, 4, 7, 150000000};
  const BoardInfo b = copy_hello_fields<BoardInfo>(h);
  EXPECT_EQ(b.board_id, 0xC033u);
  EXPECT_EQ(b.fw_version, 0x00010002u);
  EXPECT_EQ(b.float_format, FloatFormat::ieee32);
  EXPECT_EQ(b.max_batch, 128u);
  EXPECT_EQ(b.max_state, 4u);
  EXPECT_EQ(b.boot_count, 7u);
  EXPECT_EQ(b.cpu_hz, 150000000u);
  wire_status s{WIRE_STATE_FAULT, 96, 10, 2, 3, 0x1, 5};
  const BoardStatus st = copy_status_fields<BoardStatus>(s);
  EXPECT_EQ(st.state, BoardState::fault);
  EXPECT_EQ(st.next_index, 96u);
  EXPECT_EQ(st.frames_ok, 10u);
  EXPECT_EQ(st.crc_errors, 2u);
  EXPECT_EQ(st.framing_errors, 3u);
  EXPECT_EQ(st.fault_flags, 1u);
  EXPECT_EQ(st.boot_count, 5u);
}

TEST(PortForms, OneListForErrorsHelpAndDocs) {
  const std::string list = port_forms_list();
  EXPECT_EQ(list, "/dev/ttyUSB0, pty:PATH, tcp://HOST:PORT, rfc2217://HOST:PORT[?baud=N] or emulator[:ARGS]");
  auto bad = parse_port("usb0");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find(list), std::string::npos) << bad.error().message;
  std::ifstream in(RIG_SOURCE_DIR "/docs/link.md");
  std::stringstream doc;
  doc << in.rdbuf();
  ASSERT_FALSE(doc.str().empty());
  for (const PortForm& f : port_forms()) {
    // docs/link.md's table of forms holds the list's rows, word for word
    const std::string row = std::string("| `") + f.syntax + "` | " + f.meaning + " |";
    EXPECT_NE(doc.str().find(row), std::string::npos) << "docs/link.md lacks the row " << row;
    // every form the list names is one parse_port knows (example values filled in)
    std::string example = f.syntax;
    for (const auto& [from, to] : std::initializer_list<std::pair<std::string, std::string>>{
             {"PATH", "/dev/pts/9"}, {"HOST", "h"}, {"PORT", "1"}, {"[?baud=N]", "?baud=9600"}, {"[:ARGS]", ":--baud 9600"}})
      if (const auto at = example.find(from); at != std::string::npos) {
        example.replace(at, from.size(), to);
      }
    auto p = parse_port(example);
    ASSERT_TRUE(p) << example << ": " << p.error().message;
    // (a serial device this machine lacks goes to the tty path)
    EXPECT_TRUE(p->kind == f.kind || (f.kind == PortKind::serial && p->kind == PortKind::tty)) << example;
  }
}
