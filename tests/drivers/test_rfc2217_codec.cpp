// The telnet / RFC 2217 client codec, byte by byte: what it sends, how it answers each
// negotiation, IAC escaping both ways (also inside subnegotiations), NVT CR handling when BINARY
// is refused, and every server notification parsed, recorded and kept out of the data.
// The opening exchange is the one Debian's ser2net 4.3.11 (telnet(rfc2217) accepter) sends,
// captured from a real session.
#include <random>

#include <gtest/gtest.h>

#include "drivers/rfc2217_codec.hpp"

using namespace drivers::rfc2217;
using namespace drivers::rfc2217::telnet;
using Bytes = std::vector<std::uint8_t>;

namespace {

struct Decoded {
  Bytes data;
  std::vector<Event> events;
};

Decoded feed(ClientCodec& c, const Bytes& in) {
  Decoded d;
  c.decode(in, d.data, &d.events);
  return d;
}

// The same input one byte per call: must give what one call gives.
Decoded feed_bytewise(ClientCodec& c, const Bytes& in) {
  Decoded d;
  for (const std::uint8_t b : in) c.decode(std::span(&b, 1), d.data, &d.events);
  return d;
}

Bytes cat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

const Bytes kStart = {IAC, WILL, 44, IAC, WILL, 0, IAC, DO, 0, IAC, WILL, 3, IAC, DO, 3};
// ser2net 4.3.11 on connect: WILL SGA, DO SGA, WILL ECHO, DONT ECHO, DO BINARY, WILL BINARY,
// DO COM-PORT-OPTION.
const Bytes kSer2netHello = {IAC, WILL, 3, IAC, DO, 3, IAC, WILL, 1, IAC, DONT, 1, IAC, DO, 0, IAC, WILL, 0, IAC, DO, 44};
// What we then send: DONT ECHO, and the four settings for 115200 8N1 (RFC order).
const Bytes kAnswerAndSettings115200 = {IAC, DONT, 1,
                                        IAC, SB, 44, 1, 0x00, 0x01, 0xC2, 0x00, IAC, SE,
                                        IAC, SB, 44, 2, 8, IAC, SE,
                                        IAC, SB, 44, 3, 1, IAC, SE,
                                        IAC, SB, 44, 4, 1, IAC, SE};
// ser2net's answers: NOTIFY-MODEMSTATE 0, then the four confirmations.
const Bytes kSer2netReplies115200 = {IAC, SB, 44, 107, 0x00, IAC, SE,
                                     IAC, SB, 44, 101, 0x00, 0x01, 0xC2, 0x00, IAC, SE,
                                     IAC, SB, 44, 102, 8, IAC, SE,
                                     IAC, SB, 44, 103, 1, IAC, SE,
                                     IAC, SB, 44, 104, 1, IAC, SE};
// A board frame as it came through ser2net (the emulator's boot HELLO, COBS, 0x00-delimited).
const Bytes kBoardFrame = {0x00, 0x03, 0x01, 0x01, 0x01, 0x02, 0x15, 0x02, 0x01, 0x01, 0x01, 0x01, 0x01, 0x02, 0x01,
                           0x04, 0x01, 0x01, 0x80, 0x03, 0x04, 0x01, 0x01, 0x01, 0x09, 0x80, 0xd1, 0xf0, 0x08, 0x4c,
                           0x0b, 0x76, 0xf4, 0x00};

// A codec through the ser2net exchange to ready.
ClientCodec ready_codec(ComPortSettings s = {}) {
  ClientCodec c(s);
  c.start();
  (void)c.take_output();
  feed(c, kSer2netHello);
  (void)c.take_output();
  feed(c, kSer2netReplies115200);
  EXPECT_TRUE(c.ready()) << c.failure();
  return c;
}

bool has_event(const std::vector<Event>& events, EventKind kind) {
  for (const auto& e : events)
    if (e.kind == kind) return true;
  return false;
}

}  // namespace

TEST(Rfc2217Codec, StartOffersComPortBinaryAndSgaAndNothingElse) {
  ClientCodec c;
  EXPECT_FALSE(c.has_output());
  c.start();
  EXPECT_EQ(c.take_output(), kStart);
  EXPECT_FALSE(c.has_output());
  EXPECT_FALSE(c.ready());
  EXPECT_FALSE(c.failed());
}

TEST(Rfc2217Codec, Ser2netOpeningIsAnsweredThenSettingsConfirmedToReady) {
  ClientCodec c;
  c.start();
  (void)c.take_output();
  Decoded d = feed(c, cat({kSer2netHello, kBoardFrame}));
  // Only ECHO is refused; COM-PORT is agreed, so the settings follow at once.
  EXPECT_EQ(c.take_output(), kAnswerAndSettings115200);
  EXPECT_EQ(d.data, kBoardFrame);  // board bytes after the negotiation are data, untouched
  EXPECT_TRUE(c.com_port_enabled());
  EXPECT_TRUE(c.binary_in());
  EXPECT_TRUE(c.binary_out());
  EXPECT_TRUE(c.heard_telnet());
  EXPECT_FALSE(c.ready());  // the settings are not confirmed yet

  d = feed(c, kSer2netReplies115200);
  EXPECT_TRUE(d.data.empty());
  EXPECT_TRUE(c.ready());
  EXPECT_FALSE(c.has_output());
  ASSERT_FALSE(d.events.empty());
  EXPECT_EQ(d.events.back().kind, EventKind::ready);
  const ServerState& s = c.server();
  EXPECT_EQ(s.baud, 115200u);
  EXPECT_EQ(s.data_bits, 8);
  EXPECT_EQ(s.parity, 1);
  EXPECT_EQ(s.stop_bits, 1);
  EXPECT_EQ(s.modemstate, 0);
  EXPECT_EQ(s.modemstate_notifications, 1u);
  EXPECT_EQ(s.linestate_notifications, 0u);
}

TEST(Rfc2217Codec, SplittingTheInputAnywhereChangesNothing) {
  const Bytes in = cat({kSer2netHello, kBoardFrame, kSer2netReplies115200, {0x41, IAC, IAC, 0x42}});
  ClientCodec whole, bytewise;
  whole.start();
  bytewise.start();
  const Decoded a = feed(whole, in);
  const Decoded b = feed_bytewise(bytewise, in);
  EXPECT_EQ(a.data, b.data);
  EXPECT_EQ(a.events, b.events);
  EXPECT_EQ(whole.take_output(), bytewise.take_output());
  EXPECT_TRUE(whole.ready());
  EXPECT_TRUE(bytewise.ready());
  EXPECT_EQ(a.data, cat({kBoardFrame, {0x41, 0xFF, 0x42}}));
}

TEST(Rfc2217Codec, RequestsCrossingOursGetNoAnswerAndRepeatsNeverLoop) {
  ClientCodec c;
  c.start();
  (void)c.take_output();
  // The server asks for exactly what we asked for (crossing in flight): agreement, no answer.
  feed(c, {IAC, DO, 0, IAC, WILL, 0, IAC, DO, 3, IAC, WILL, 3});
  EXPECT_FALSE(c.has_output());
  // Repeating an agreed state gets no answer either (RFC 1143: no negotiation loops).
  feed(c, {IAC, WILL, 0, IAC, DO, 0, IAC, WILL, 3});
  EXPECT_FALSE(c.has_output());
  EXPECT_TRUE(c.binary_in());
  EXPECT_TRUE(c.binary_out());
}

TEST(Rfc2217Codec, OptionsWeDoNotKnowAreRefusedOnce) {
  ClientCodec c;
  c.start();
  (void)c.take_output();
  feed(c, {IAC, DO, 24, IAC, WILL, 5, IAC, DO, 1, IAC, WILL, 1, IAC, DONT, 24, IAC, WONT, 5});
  // TERMINAL-TYPE and our ECHO: WONT; the server's STATUS and ECHO: DONT. Their later
  // DONT/WONT for options that are already off need no answer.
  EXPECT_EQ(c.take_output(), (Bytes{IAC, WONT, 24, IAC, DONT, 5, IAC, WONT, 1, IAC, DONT, 1}));
}

TEST(Rfc2217Codec, RefusedComPortOptionFailsWithAReason) {
  ClientCodec c;
  c.start();
  (void)c.take_output();
  Decoded d = feed(c, {IAC, DONT, 44});
  EXPECT_TRUE(c.failed());
  EXPECT_FALSE(c.ready());
  EXPECT_NE(c.failure().find("refused the Com Port Control Option"), std::string::npos) << c.failure();
  EXPECT_NE(c.failure().find("telnet(rfc2217)"), std::string::npos) << c.failure();
  EXPECT_TRUE(has_event(d.events, EventKind::option_refused));
  EXPECT_TRUE(has_event(d.events, EventKind::failed));
  EXPECT_FALSE(c.has_output());  // our WILL was answered with DONT: nothing more to say (RFC 1143)
}

TEST(Rfc2217Codec, ComPortWithdrawnLaterAlsoFails) {
  ClientCodec c = ready_codec();
  feed(c, {IAC, DONT, 44});
  EXPECT_TRUE(c.failed());
  EXPECT_EQ(c.take_output(), (Bytes{IAC, WONT, 44}));  // acknowledging the withdrawal
}

TEST(Rfc2217Codec, ASettingAnsweredWithAnotherValueFails) {
  ClientCodec c;
  c.start();
  (void)c.take_output();
  feed(c, kSer2netHello);
  (void)c.take_output();
  // The server can only do 9600 (RFC 2217: the reply is the value in use).
  feed(c, {IAC, SB, 44, 101, 0x00, 0x00, 0x25, 0x80, IAC, SE, IAC, SB, 44, 102, 8, IAC, SE,
           IAC, SB, 44, 103, 1, IAC, SE, IAC, SB, 44, 104, 1, IAC, SE});
  EXPECT_TRUE(c.failed());
  EXPECT_FALSE(c.ready());
  EXPECT_EQ(c.failure(), "the server set the port to 9600 8N1 when asked for 115200 8N1");
}

TEST(Rfc2217Codec, OtherSettingsGoOutAsAskedAndAreCheckedToo) {
  ComPortSettings s;
  s.baud = 2000000;
  s.data_bits = 7;
  s.parity = Parity::even;
  s.stop_bits = StopBits::two;
  ClientCodec c(s);
  c.start();
  (void)c.take_output();
  feed(c, {IAC, DO, 44});
  EXPECT_EQ(c.take_output(), (Bytes{IAC, SB, 44, 1, 0x00, 0x1E, 0x84, 0x80, IAC, SE, IAC, SB, 44, 2, 7, IAC, SE,
                                    IAC, SB, 44, 3, 3, IAC, SE, IAC, SB, 44, 4, 2, IAC, SE}));
  feed(c, {IAC, WILL, 0, IAC, DO, 0});
  feed(c, {IAC, SB, 44, 101, 0x00, 0x1E, 0x84, 0x80, IAC, SE, IAC, SB, 44, 102, 7, IAC, SE,
           IAC, SB, 44, 103, 3, IAC, SE});
  EXPECT_FALSE(c.ready());  // stop bits not answered yet
  feed(c, {IAC, SB, 44, 104, 1, IAC, SE});
  EXPECT_TRUE(c.failed());
  EXPECT_EQ(c.failure(), "the server set the port to 2000000 7E1 when asked for 2000000 7E2");
}

TEST(Rfc2217Codec, ReadyWaitsForTheBinaryAnswers) {
  ClientCodec c;
  c.start();
  (void)c.take_output();
  feed(c, {IAC, DO, 44});
  (void)c.take_output();
  feed(c, kSer2netReplies115200);
  EXPECT_FALSE(c.ready());  // BINARY still being negotiated: data encoding not known yet
  feed(c, {IAC, DO, 0});
  EXPECT_FALSE(c.ready());
  feed(c, {IAC, WONT, 0});  // the server will not send binary: an NVT stream that way
  EXPECT_TRUE(c.ready());
  EXPECT_TRUE(c.binary_out());
  EXPECT_FALSE(c.binary_in());
}

TEST(Rfc2217Codec, IacIsDoubledOutgoingAndUndoubledIncoming) {
  ClientCodec c = ready_codec();
  Bytes out;
  c.encode(Bytes{0x00, 0xFF, 0x41, 0xFF, 0xFF, 0x0D, 0x0A}, out);
  EXPECT_EQ(out, (Bytes{0x00, 0xFF, 0xFF, 0x41, 0xFF, 0xFF, 0xFF, 0xFF, 0x0D, 0x0A}));  // binary: CR stays bare
  EXPECT_EQ(c.server().iac_bytes_out, 3u);
  const Decoded d = feed(c, out);
  EXPECT_EQ(d.data, (Bytes{0x00, 0xFF, 0x41, 0xFF, 0xFF, 0x0D, 0x0A}));
  EXPECT_TRUE(d.events.empty());
  EXPECT_EQ(c.server().iac_bytes_in, 3u);
  // An escape split across two reads is still one data byte.
  Bytes data;
  c.decode(Bytes{0x10, IAC}, data);
  EXPECT_EQ(data, Bytes{0x10});
  c.decode(Bytes{IAC, 0x11}, data);
  EXPECT_EQ(data, (Bytes{0x10, 0xFF, 0x11}));
}

TEST(Rfc2217Codec, EveryByteValueRoundTripsInBinaryMode) {
  ClientCodec c = ready_codec();
  Bytes all(256 * 4);
  std::mt19937 rng(7);
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = i < 256 ? static_cast<std::uint8_t>(i) : static_cast<std::uint8_t>(rng());
  Bytes wire;
  c.encode(all, wire);
  std::size_t expected_size = 0;
  for (const auto b : all) expected_size += ClientCodec::encoded_size(b, true);
  EXPECT_EQ(wire.size(), expected_size);
  EXPECT_EQ(feed(c, wire).data, all);
  EXPECT_EQ(feed_bytewise(c, wire).data, all);
}

TEST(Rfc2217Codec, WithoutBinaryCrIsSentAsCrNulAndCrNulReadAsCr) {
  ClientCodec c;
  c.start();
  (void)c.take_output();
  feed(c, {IAC, DONT, 0, IAC, WONT, 0});  // no BINARY either way: RFC 854 NVT rules
  EXPECT_FALSE(c.binary_out());
  EXPECT_FALSE(c.binary_in());
  Bytes out;
  c.encode(Bytes{0x0D, 0x0A, 0x0D, 0x00, 0xFF, 0x0D}, out);
  EXPECT_EQ(out, (Bytes{0x0D, 0x00, 0x0A, 0x0D, 0x00, 0x00, 0xFF, 0xFF, 0x0D, 0x00}));
  EXPECT_EQ(ClientCodec::encoded_size(0x0D, false), 2u);
  EXPECT_EQ(ClientCodec::encoded_size(0x0D, true), 1u);
  // Incoming: CR NUL -> CR; CR LF and a CR before a telnet command stay as they are.
  const Decoded d = feed_bytewise(c, {0x41, 0x0D, 0x00, 0x42, 0x0D, 0x0A, 0x0D, IAC, NOP, 0x00, 0x0D, 0x00});
  EXPECT_EQ(d.data, (Bytes{0x41, 0x0D, 0x42, 0x0D, 0x0A, 0x0D, 0x00, 0x0D}));
  EXPECT_EQ(feed(c, out).data, (Bytes{0x0D, 0x0A, 0x0D, 0x00, 0xFF, 0x0D}));
}

TEST(Rfc2217Codec, NotificationsAreRecordedAndNeverReachTheData) {
  ClientCodec c = ready_codec();
  const Bytes in = {0x41, 0x42,
                    IAC, SB, 44, 106, 0x12, IAC, SE,  // LINESTATE: break + overrun
                    0x43,
                    IAC, SB, 44, 107, 0xB0, IAC, SE,  // MODEMSTATE: CD, DSR, CTS
                    IAC, SB, 44, 106, 0x60, IAC, SE,  // LINESTATE: registers empty, no error
                    0x44};
  const Decoded d = feed_bytewise(c, in);
  EXPECT_EQ(d.data, (Bytes{0x41, 0x42, 0x43, 0x44}));
  ASSERT_EQ(d.events.size(), 3u);
  EXPECT_EQ(d.events[0], (Event{EventKind::linestate, 106, 0x12, {}}));
  EXPECT_EQ(d.events[1], (Event{EventKind::modemstate, 107, 0xB0, {}}));
  EXPECT_EQ(d.events[2], (Event{EventKind::linestate, 106, 0x60, {}}));
  const ServerState& s = c.server();
  EXPECT_EQ(s.linestate, 0x60);
  EXPECT_EQ(s.modemstate, 0xB0);
  EXPECT_EQ(s.linestate_notifications, 2u);
  EXPECT_EQ(s.modemstate_notifications, 2u);  // + the one during negotiation
  EXPECT_EQ(s.line_errors, 1u);
  EXPECT_TRUE(c.ready());
  EXPECT_FALSE(c.has_output());
}

TEST(Rfc2217Codec, A0xFFInsideASubnegotiationIsDoubledBothWays) {
  ComPortSettings s;
  s.baud = 0x0001FFFF;  // 131071: two 0xFF bytes in the SET-BAUDRATE value
  ClientCodec c(s);
  c.start();
  (void)c.take_output();
  feed(c, {IAC, DO, 44, IAC, DO, 0, IAC, WILL, 0});
  const Bytes out = c.take_output();
  const Bytes baud_cmd = {IAC, SB, 44, 1, 0x00, 0x01, 0xFF, 0xFF, 0xFF, 0xFF, IAC, SE};
  ASSERT_GE(out.size(), baud_cmd.size());
  EXPECT_EQ(Bytes(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(baud_cmd.size())), baud_cmd);
  Decoded d = feed_bytewise(c, {IAC, SB, 44, 101, 0x00, 0x01, 0xFF, 0xFF, 0xFF, 0xFF, IAC, SE,
                                IAC, SB, 44, 102, 8, IAC, SE, IAC, SB, 44, 103, 1, IAC, SE, IAC, SB, 44, 104, 1, IAC, SE});
  EXPECT_TRUE(d.data.empty());
  EXPECT_EQ(c.server().baud, 0x0001FFFFu);
  EXPECT_TRUE(c.ready()) << c.failure();
}

TEST(Rfc2217Codec, TelnetCommandsAndForeignSubnegotiationsAreDropped) {
  ClientCodec c = ready_codec();
  Bytes in = {0x01, IAC, NOP, 0x02, IAC, GA, IAC, DM, IAC, BRK, IAC, AYT, 0x03, IAC, SE,
              IAC, SB, 24, 1, IAC, SE,         // TERMINAL-TYPE SEND: not ours
              IAC, SB, 44, 12, 3, IAC, SE,     // a client command code from the server
              IAC, SB, 44, 150, 1, IAC, SE,    // unknown server command
              IAC, SB, 44, 101, 1, 2, IAC, SE,  // a baud reply of the wrong length
              IAC, SB, IAC, SE,                // empty
              0x04};
  const Decoded d = feed_bytewise(c, in);
  EXPECT_EQ(d.data, (Bytes{0x01, 0x02, 0x03, 0x04}));
  EXPECT_EQ(c.server().telnet_commands, 6u);  // NOP, GA, DM, BRK, AYT, stray SE
  EXPECT_EQ(c.server().ignored_subnegotiations, 5u);
  EXPECT_EQ(c.server().baud, 115200u);  // the malformed reply changed nothing
  EXPECT_TRUE(c.ready());
  EXPECT_FALSE(c.has_output());
}

TEST(Rfc2217Codec, AnOverlongOrInterruptedSubnegotiationIsDroppedAndDataResumes) {
  ClientCodec c = ready_codec();
  Bytes in = {IAC, SB, 44, 100};
  in.insert(in.end(), 1000, 'x');  // a "signature" far longer than anything real
  in.insert(in.end(), {IAC, SE, 0x05});
  Decoded d = feed(c, in);
  EXPECT_EQ(d.data, Bytes{0x05});
  EXPECT_EQ(c.server().ignored_subnegotiations, 1u);
  EXPECT_TRUE(c.server().signature.empty());
  // IAC + a command inside a subnegotiation ends it; the command is taken as a command.
  d = feed(c, {IAC, SB, 44, 106, IAC, WILL, 0x42, 0x06});
  EXPECT_EQ(d.data, Bytes{0x06});
  EXPECT_EQ(c.server().ignored_subnegotiations, 2u);
  EXPECT_EQ(c.take_output(), (Bytes{IAC, DONT, 0x42}));
}

TEST(Rfc2217Codec, SignatureRequestIsAnsweredAndTheServersIsKept) {
  ClientCodec c = ready_codec();
  Decoded d = feed(c, {IAC, SB, 44, 100, IAC, SE});
  EXPECT_EQ(c.take_output(), (Bytes{IAC, SB, 44, 0, 'r', 'i', 'g', IAC, SE}));
  EXPECT_TRUE(has_event(d.events, EventKind::signature_requested));
  d = feed(c, {IAC, SB, 44, 100, 's', 'e', 'r', '2', 'n', 'e', 't', IAC, SE});
  EXPECT_EQ(c.server().signature, "ser2net");
  EXPECT_TRUE(d.data.empty());
}

TEST(Rfc2217Codec, FlowControlSuspendAndResume) {
  ClientCodec c = ready_codec();
  feed(c, {IAC, SB, 44, 108, IAC, SE});
  EXPECT_TRUE(c.server().flow_suspended);
  const Decoded d = feed(c, {0x07, IAC, SB, 44, 109, IAC, SE});
  EXPECT_FALSE(c.server().flow_suspended);
  EXPECT_EQ(d.data, Bytes{0x07});
  EXPECT_TRUE(has_event(d.events, EventKind::flow_resume));
}

TEST(Rfc2217Codec, UnsolicitedSettingChangesAfterReadyAreRecorded) {
  ClientCodec c = ready_codec();
  const Decoded d = feed(c, {IAC, SB, 44, 101, 0x00, 0x00, 0x25, 0x80, IAC, SE});
  EXPECT_EQ(c.server().baud, 9600u);
  ASSERT_EQ(d.events.size(), 1u);
  EXPECT_EQ(d.events[0], (Event{EventKind::baud, 101, 9600, {}}));
  EXPECT_TRUE(c.ready());  // the transport decides what a changed line means; the codec records it
}

TEST(Rfc2217Codec, ARawStreamIsNotTelnet) {
  ClientCodec c;
  c.start();
  (void)c.take_output();
  const Decoded d = feed(c, kBoardFrame);
  EXPECT_FALSE(c.heard_telnet());
  EXPECT_FALSE(c.ready());
  EXPECT_EQ(d.data, kBoardFrame);
}

TEST(Rfc2217Codec, SettingsText) {
  EXPECT_EQ(to_string(ComPortSettings{}), "115200 8N1");
  EXPECT_EQ(to_string(ComPortSettings{9600, 7, Parity::odd, StopBits::one_and_a_half}), "9600 7O1.5");
}

TEST(Rfc2217Codec, APartialWriteOwesTheRestOfASplitEscape) {
  const Bytes data = {0x41, 0xFF, 0x42, 0x0D, 0x43};
  // binary: wire = 41 FF FF 42 0D 43
  auto p = account_partial_write(data, true, 0);
  EXPECT_EQ(p.data_bytes, 0u);
  EXPECT_EQ(p.owed_begin, p.owed_end);
  p = account_partial_write(data, true, 2);  // 41 FF | FF ...: the 0xFF counts as written, its twin is owed
  EXPECT_EQ(p.data_bytes, 2u);
  EXPECT_EQ(p.owed_begin, 2u);
  EXPECT_EQ(p.owed_end, 3u);
  p = account_partial_write(data, true, 3);  // the whole escape went out
  EXPECT_EQ(p.data_bytes, 2u);
  EXPECT_EQ(p.owed_begin, p.owed_end);
  p = account_partial_write(data, true, 6);
  EXPECT_EQ(p.data_bytes, 5u);
  EXPECT_EQ(p.owed_begin, p.owed_end);
  // NVT: wire = 41 FF FF 42 0D 00 43; cut after the CR: its NUL is owed
  p = account_partial_write(data, false, 5);
  EXPECT_EQ(p.data_bytes, 4u);
  EXPECT_EQ(p.owed_begin, 5u);
  EXPECT_EQ(p.owed_end, 6u);
}
