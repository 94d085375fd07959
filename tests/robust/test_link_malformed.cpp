// #12 item 11: malformed FILTERED replies (CRC-valid frames that do not fit the SAMPLES they
// answer: a board bug, not line noise) are named, and a board that answers only with those fails
// at once. Before: they were counted as "unexpected frames", every batch was resent until the
// retransmission budget ran out (41 s on the scenario's timings), and the error said "board not
// answering: SAMPLES at sample index 0 sent 200 times without a reply". The sans-I/O protocol
// (drivers/link_protocol.hpp) with made-up time and replies packed by the real wire codec.
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "drivers/link_protocol.hpp"

#include "../common/protocol_support.hpp"

using namespace drivers;

namespace {

const LinkTime T0 = LinkTime{} + std::chrono::hours(1);
LinkTime at(double ms) {
  return T0 + std::chrono::duration_cast<LinkClock::duration>(std::chrono::duration<double, std::milli>(ms));
}

StreamPlan plan() {
  StreamPlan p;
  p.batch_samples = 10;
  p.window_frames = 4;
  p.frame_timeout_ms = 1000;
  p.min_frame_timeout_ms = 40;
  p.adaptive_timeout = false;
  p.max_transmissions = 200;
  p.link_timeout_ms = 3000;
  p.boot_count = 1;
  p.link = "test line";
  return p;
}

// A FILTERED reply to `seq` for [first, first + count).
wire_frame filtered(unsigned seq, std::size_t first, unsigned count) {
  wire_filtered m{};
  m.first_index = static_cast<dsp_u32>(first);
  m.count = count;
  m.cycles = 100;
  for (unsigned i = 0; i < count; ++i) m.words[i] = 0x01000000u + i;
  wire_frame f{};
  EXPECT_EQ(wire_pack_filtered(&f, &m), WIRE_OK);
  f.version = WIRE_PROTOCOL_VERSION;
  f.seq = seq;
  return f;
}

struct Line {
  std::vector<std::uint32_t> in = std::vector<std::uint32_t>(100, 0x40000000u), out = std::vector<std::uint32_t>(100, 0);
  SeqCounter seqs;
  StreamProtocol proto{plan(), in, out, seqs, T0};
  std::vector<Transmission> send(LinkTime now) {
    return test_common::send_all(proto, now);
  }
};

}  // namespace

TEST(MalformedReplies, ABoardAnsweringOnlyWithWrongCountsFailsAtOnceSayingWhatIsWrong) {
  Line l;
  const auto sent = l.send(T0);
  ASSERT_EQ(sent.size(), 4u);  // the window
  // Each reply echoes its request's seq and first_index but carries 9 samples for a batch of 10.
  for (std::size_t i = 0; i < sent.size(); ++i) l.proto.on_frame(filtered(sent[i].seq, sent[i].first_index, 9), at(1));
  ASSERT_EQ(l.proto.state(), StreamState::failed) << "failed within the first window, no timeout waited for";
  ASSERT_TRUE(l.proto.error().has_value());
  EXPECT_EQ(l.proto.error()->kind, ErrorKind::protocol);
  const std::string& msg = l.proto.error()->message;
  EXPECT_NE(msg.find("the board's replies are malformed: 4 FILTERED replies in a row"), std::string::npos) << msg;
  EXPECT_NE(msg.find("count 9 where the batch at sample index 30 has 10"), std::string::npos) << msg;
  EXPECT_NE(msg.find("output complete through sample index 0 of 100; link test line"), std::string::npos) << msg;
  EXPECT_EQ(msg.find("not answering"), std::string::npos) << msg;
}

TEST(MalformedReplies, MisalignedAndOutOfRangeRepliesAreNamedToo) {
  Line l;
  const auto sent = l.send(T0);
  l.proto.on_frame(filtered(sent[0].seq, 5, 10), at(1));    // not a batch boundary
  l.proto.on_frame(filtered(sent[1].seq, 200, 10), at(1));  // beyond the run
  l.proto.on_frame(filtered(sent[2].seq, 20, 10), at(1));   // a good reply resets the run of bad ones
  EXPECT_EQ(l.proto.state(), StreamState::running);
  l.proto.on_frame(filtered(sent[3].seq, 35, 10), at(1));
  EXPECT_EQ(l.proto.state(), StreamState::running);
  // Then the board stops answering: the timeout's message still says what the replies were.
  for (double t = 2; l.proto.state() == StreamState::running && t < 1e7; t += 500) {
    l.send(at(t));
    l.proto.on_tick(at(t));
  }
  ASSERT_TRUE(l.proto.error().has_value());
  const std::string& msg = l.proto.error()->message;
  EXPECT_NE(msg.find("malformed replies in all, last: FILTERED seq " + std::to_string(sent[3].seq)), std::string::npos)
      << msg;
  EXPECT_NE(msg.find("first_index 35 is no batch boundary (batch 10 samples)"), std::string::npos) << msg;
}
