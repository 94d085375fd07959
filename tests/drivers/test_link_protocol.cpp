// The link protocol without I/O (drivers/link_protocol.hpp), transition by transition: no thread,
// no transport, no sleep. Time is made up (at(ms)); the board's replies are built by hand with
// the real wire codec, and the host's frames are decoded with it. Expected values come from
// docs/protocol.md and RFC 6298, worked out by hand in the comments.
#include <chrono>
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "drivers/frame_io.hpp"
#include "drivers/link_protocol.hpp"

#include "../common/protocol_support.hpp"

using namespace drivers;

namespace {

const LinkTime T0 = LinkTime{} + std::chrono::hours(1);

LinkTime at(double ms) {
  return T0 + std::chrono::duration_cast<LinkClock::duration>(std::chrono::duration<double, std::milli>(ms));
}

std::vector<std::uint32_t> ramp(std::size_t n) {
  std::vector<std::uint32_t> w(n);
  for (std::size_t i = 0; i < n; ++i) w[i] = 0x40000000u + 3 * static_cast<std::uint32_t>(i);
  return w;
}

// The one SAMPLES frame in a transmission's bytes.
wire_samples decode_samples(const Transmission& t) {
  FrameDecoder dec;
  int frames = 0;
  wire_samples s{};
  dec.push(t.bytes, [&](int rc, wire_frame& f) {
    ++frames;
    EXPECT_EQ(rc, WIRE_OK);
    EXPECT_EQ(f.type, unsigned{WIRE_SAMPLES});
    EXPECT_EQ(f.seq, unsigned{t.seq});
    EXPECT_EQ(f.version, unsigned{WIRE_PROTOCOL_VERSION});
    EXPECT_EQ(wire_unpack_samples(&f, &s), WIRE_OK);
  });
  EXPECT_EQ(frames, 1);
  return s;
}

// A board reply with the given seq, packed by the real codec.
template <class Payload>
wire_frame board_frame(unsigned seq, const Payload& payload, int (*pack)(wire_frame*, const Payload*)) {
  wire_frame f{};
  EXPECT_EQ(pack(&f, &payload), WIRE_OK);
  f.version = WIRE_PROTOCOL_VERSION;
  f.seq = seq;
  return f;
}

// FILTERED carrying ~input (or `fill` when non-zero) for [first, first + count).
wire_frame filtered(unsigned seq, const std::vector<std::uint32_t>& in, std::size_t first, unsigned count,
                    std::uint32_t fill = 0, std::uint32_t cycles = 100) {
  wire_filtered m{};
  m.first_index = static_cast<dsp_u32>(first);
  m.count = count;
  m.cycles = cycles;
  for (unsigned i = 0; i < count; ++i) m.words[i] = fill ? fill : ~in[first + i];
  return board_frame(seq, m, wire_pack_filtered);
}

wire_frame nak(unsigned seq, unsigned reason, std::uint32_t expected) {
  return board_frame(seq, wire_nak{reason, expected}, wire_pack_nak);
}
wire_frame error(unsigned seq, unsigned code, std::uint32_t detail) {
  return board_frame(seq, wire_error{code, detail}, wire_pack_error);
}
wire_frame ack(unsigned seq, unsigned acked) { return board_frame(seq, wire_ack{acked}, wire_pack_ack); }
wire_frame hello(unsigned seq, std::uint32_t boot_count, unsigned proto_version = WIRE_PROTOCOL_VERSION) {
  return board_frame(seq, wire_hello{7, 0x00010002, proto_version, WIRE_FLOAT_C3X, WIRE_MAX_SAMPLES, 4, boot_count, 75000000},
                     wire_pack_hello);
}

StreamPlan plan(unsigned batch, unsigned window) {
  StreamPlan p;
  p.batch_samples = batch;
  p.window_frames = window;
  p.frame_timeout_ms = 1000;
  p.min_frame_timeout_ms = 40;
  p.adaptive_timeout = false;  // a fixed 1000 ms timer unless a test says otherwise
  p.max_transmissions = 16;
  p.link_timeout_ms = 3000;
  p.boot_count = 1;
  p.link = "test line";
  return p;
}

// One stream over `n` ramp samples, with helpers that send what the protocol asks for.
struct Stream {
  Stream(StreamPlan p, std::size_t n, std::uint16_t last_seq = 0)
      : in(ramp(n)), out(n, 0), seqs(last_seq), proto(std::move(p), in, out, seqs, T0) {}

  // Every transmission the protocol wants at `now`, each written at once.
  std::vector<Transmission> send(LinkTime now) {
    return test_common::send_all(proto, now);
  }
  std::vector<std::size_t> firsts(const std::vector<Transmission>& ts) {
    std::vector<std::size_t> f;
    for (const auto& t : ts) f.push_back(t.first_index);
    return f;
  }
  bool output_matches(std::size_t from, std::size_t to) const {
    for (std::size_t i = from; i < to; ++i)
      if (out[i] != ~in[i]) return false;
    return true;
  }

  std::vector<std::uint32_t> in, out;
  SeqCounter seqs;
  StreamProtocol proto;
};

using Firsts = std::vector<std::size_t>;

}  // namespace

// ---- the seq-0 rule --------------------------------------------------------------------------

TEST(SeqCounter, StartsAtOneAndSkipsZeroOnWrap) {
  SeqCounter fresh;
  EXPECT_EQ(fresh.next(), 1u);
  SeqCounter s(65534);
  EXPECT_EQ(s.next(), 65535u);
  EXPECT_EQ(s.next(), 1u);
  EXPECT_EQ(s.next(), 2u);
}

TEST(StreamProtocol, NeverSendsSeqZeroAcrossTheWrap) {
  Stream r(plan(10, 4), 100, 65533);
  std::vector<unsigned> seqs;
  for (const auto& t : r.send(T0)) seqs.push_back(t.seq);
  EXPECT_EQ(seqs, (std::vector<unsigned>{65534, 65535, 1, 2}));
}

TEST(BootHello, OnlySeqZeroHelloIsTheBoardsBootAnnouncement) {
  ASSERT_TRUE(boot_hello(hello(0, 3)));
  EXPECT_EQ(boot_hello(hello(0, 3))->boot_count, 3u);
  EXPECT_FALSE(boot_hello(hello(5, 3)));             // a reply to a host HELLO
  EXPECT_FALSE(boot_hello(error(0, WIRE_ERR_NUMERIC, 1)));  // seq 0 but no HELLO
}

// ---- the window ------------------------------------------------------------------------------

TEST(StreamProtocol, FillsTheWindowInIndexOrderThenWaits) {
  Stream r(plan(10, 4), 95);
  const auto sent = r.send(T0);
  ASSERT_EQ(r.firsts(sent), (Firsts{0, 10, 20, 30}));
  for (std::size_t k = 0; k < sent.size(); ++k) {
    EXPECT_EQ(sent[k].seq, k + 1);
    const wire_samples s = decode_samples(sent[k]);
    EXPECT_EQ(s.first_index, sent[k].first_index);
    ASSERT_EQ(s.count, 10u);
    for (unsigned i = 0; i < s.count; ++i) EXPECT_EQ(s.words[i], r.in[sent[k].first_index + i]);
  }
  EXPECT_EQ(r.proto.next_transmission_time(), LinkTime::max());  // window full: wait for a reply
  EXPECT_EQ(r.proto.state(), StreamState::running);
  EXPECT_EQ(r.proto.stats(T0).frames_sent, 4u);
}

TEST(StreamProtocol, InOrderRepliesDeliverOutputAndSlideTheWindow) {
  Stream r(plan(10, 4), 95);
  r.send(T0);
  r.proto.on_frame(filtered(1, r.in, 0, 10), at(5));
  EXPECT_EQ(r.proto.samples_done(), 10u);
  EXPECT_TRUE(r.output_matches(0, 10));
  EXPECT_EQ(r.out[10], 0u);  // nothing beyond what was answered
  const auto next = r.send(at(5));
  ASSERT_EQ(r.firsts(next), (Firsts{40}));
  EXPECT_EQ(next[0].seq, 5u);
}

TEST(StreamProtocol, ShortLastBatchAndCompletion) {
  Stream r(plan(10, 4), 25);
  const auto sent = r.send(T0);
  ASSERT_EQ(r.firsts(sent), (Firsts{0, 10, 20}));
  EXPECT_EQ(sent[2].count, 5u);
  EXPECT_EQ(decode_samples(sent[2]).count, 5u);
  r.proto.on_frame(filtered(1, r.in, 0, 10), at(1));
  r.proto.on_frame(filtered(2, r.in, 10, 10), at(2));
  EXPECT_EQ(r.proto.state(), StreamState::running);
  r.proto.on_frame(filtered(3, r.in, 20, 5), at(3));
  EXPECT_EQ(r.proto.state(), StreamState::complete);
  EXPECT_EQ(r.proto.samples_done(), 25u);
  EXPECT_TRUE(r.output_matches(0, 25));
  EXPECT_FALSE(r.proto.next_transmission(at(3)));
}

TEST(StreamProtocol, EmptyInputIsCompleteAtOnce) {
  Stream r(plan(10, 4), 0);
  EXPECT_EQ(r.proto.state(), StreamState::complete);
  EXPECT_FALSE(r.proto.next_transmission(T0));
}

TEST(StreamProtocol, StatisticsFromTheInjectedClock) {
  // Window 1: sends at 0, 10, 30 ms, replies 4, 6 and 8 ms later. RTTs {4, 6, 8}: median 6,
  // p99 = 6 + (8 - 6) * (0.99 * 2 - 1) = 7.96, max 8. 30 samples in 40 ms = 750 samples/s.
  Stream r(plan(10, 1), 30);
  const double sends[] = {0, 10, 30}, rtts[] = {4, 6, 8};
  for (int k = 0; k < 3; ++k) {
    const auto t = r.send(at(sends[k]));
    ASSERT_EQ(t.size(), 1u);
    r.proto.on_frame(filtered(t[0].seq, r.in, t[0].first_index, 10, 0, 1000 + 100 * k), at(sends[k] + rtts[k]));
  }
  const LinkStats s = r.proto.stats(at(40));
  EXPECT_EQ(s.rtt_count, 3u);
  EXPECT_DOUBLE_EQ(s.rtt_median_ms, 6.0);
  EXPECT_NEAR(s.rtt_p99_ms, 7.96, 1e-9);
  EXPECT_DOUBLE_EQ(s.rtt_max_ms, 8.0);
  EXPECT_DOUBLE_EQ(s.duration_s, 0.040);
  EXPECT_DOUBLE_EQ(s.samples_per_s, 750.0);
  EXPECT_EQ(s.samples, 30u);
  EXPECT_EQ(s.samples_done, 30u);
  EXPECT_DOUBLE_EQ(s.board_cycles_per_batch_mean, 1100.0);
  EXPECT_EQ(s.board_cycles_per_batch_max, 1200u);
  EXPECT_EQ(s.frames_sent, 3u);
  EXPECT_EQ(s.frames_received, 3u);
  EXPECT_EQ(s.batch_samples, 10u);
  EXPECT_EQ(s.window_frames, 1u);
}

// ---- duplicates and stray frames ----------------------------------------------------------------

TEST(StreamProtocol, DuplicateRepliesAreDroppedAndCounted) {
  Stream r(plan(10, 4), 40);
  r.send(T0);
  r.proto.on_frame(filtered(1, r.in, 0, 10), at(1));
  // The same batch again (a duplicated frame, or the reply to a resend), with other words: the
  // first reply stands.
  r.proto.on_frame(filtered(1, r.in, 0, 10, 0xdeadbeef), at(2));
  const LinkStats s = r.proto.stats(at(2));
  EXPECT_EQ(s.duplicates, 1u);
  EXPECT_EQ(s.samples, 10u);
  EXPECT_TRUE(r.output_matches(0, 10));
}

TEST(StreamProtocol, StrayRepliesAreCountedNotDelivered) {
  Stream r(plan(10, 4), 40);
  r.send(T0);
  r.proto.on_frame(filtered(999, r.in, 0, 10), at(1));  // no transmission had seq 999
  r.proto.on_frame(filtered(1, r.in, 5, 10), at(1));    // not on a batch boundary
  r.proto.on_frame(filtered(1, r.in, 0, 9), at(1));     // wrong count for batch 0
  r.proto.on_frame(filtered(1, r.in, 40, 10, 0x1234), at(1));  // beyond the input
  r.proto.on_frame(ack(1, WIRE_SAMPLES), at(1));        // a type that answers no SAMPLES
  r.proto.on_frame(hello(2, 1), at(1));                 // a HELLO that is no boot HELLO
  const LinkStats s = r.proto.stats(at(1));
  EXPECT_EQ(s.unexpected_frames, 6u);
  EXPECT_EQ(s.samples, 0u);
  EXPECT_EQ(r.out, std::vector<std::uint32_t>(40, 0));
  EXPECT_EQ(r.proto.state(), StreamState::running);
}

// ---- losses -----------------------------------------------------------------------------------

TEST(StreamProtocol, AReplyToALaterTransmissionResendsEarlierUnansweredOnesAtOnce) {
  Stream r(plan(10, 4), 100);
  r.send(T0);  // seqs 1..4 for batches 0..3
  // The board answers in order, so the reply to seq 3 proves seqs 1 and 2 (or their replies)
  // were lost: resend batches 0 and 1 now, not after a timeout; batch 3 (seq 4) is still due.
  r.proto.on_frame(filtered(3, r.in, 20, 10), at(5));
  EXPECT_EQ(r.proto.samples_done(), 0u);
  EXPECT_TRUE(r.output_matches(20, 30));  // held out of order
  const auto resent = r.send(at(5));
  ASSERT_EQ(r.firsts(resent), (Firsts{0, 10}));
  EXPECT_EQ(resent[0].seq, 5u);
  EXPECT_EQ(resent[1].seq, 6u);
  EXPECT_EQ(r.proto.stats(at(5)).retransmits, 2u);
  EXPECT_EQ(r.proto.stats(at(5)).timeouts, 0u);
  // The replayed replies arrive: output through batch 2. The reply to seq 5 also proves that seq
  // 4 (batch 3, sent before it) went unanswered, so batch 3 goes again with the new ones.
  r.proto.on_frame(filtered(5, r.in, 0, 10), at(6));
  r.proto.on_frame(filtered(6, r.in, 10, 10), at(7));
  EXPECT_EQ(r.proto.samples_done(), 30u);
  EXPECT_EQ(r.firsts(r.send(at(7))), (Firsts{30, 40, 50, 60}));
  EXPECT_EQ(r.proto.stats(at(7)).retransmits, 3u);
}

TEST(StreamProtocol, NakGapGoesBackToTheOldestAndIgnoresNaksFromBeforeTheRewind) {
  Stream r(plan(10, 4), 100);
  r.send(T0);  // batch 0 (seq 1) is lost on the way; the board NAKs seqs 2, 3, 4 with GAP 0
  r.proto.on_frame(nak(2, WIRE_NAK_GAP, 0), at(3));
  const auto resent = r.send(at(3));
  ASSERT_EQ(r.firsts(resent), (Firsts{0, 10, 20, 30}));
  EXPECT_EQ(resent[0].seq, 5u);
  // The NAKs to seqs 3 and 4 answer transmissions from before the rewind: no second rewind.
  r.proto.on_frame(nak(3, WIRE_NAK_GAP, 0), at(4));
  r.proto.on_frame(nak(4, WIRE_NAK_GAP, 0), at(4));
  EXPECT_TRUE(r.send(at(4)).empty());
  const LinkStats s = r.proto.stats(at(4));
  EXPECT_EQ(s.naks_gap, 3u);
  EXPECT_EQ(s.retransmits, 4u);
  // A NAK to a transmission after the rewind does rewind again.
  r.proto.on_frame(nak(6, WIRE_NAK_GAP, 0), at(5));
  EXPECT_EQ(r.firsts(r.send(at(5))), (Firsts{0, 10, 20, 30}));
}

TEST(StreamProtocol, NakGapBehindTheHeldOutputIsABoardReset) {
  Stream r(plan(10, 4), 100);
  r.send(T0);
  r.proto.on_frame(filtered(1, r.in, 0, 10), at(1));
  r.proto.on_frame(nak(2, WIRE_NAK_GAP, 0), at(2));  // the board wants sample 0 again: it lost state
  ASSERT_EQ(r.proto.state(), StreamState::failed);
  EXPECT_EQ(r.proto.error()->kind, ErrorKind::board_reset);
  EXPECT_EQ(r.proto.error()->message,
            "board reset detected at sample index 10 (the board expects sample index 0 although it already returned "
            "output through 10); the run stopped there (output valid through sample index 10); link test line");
}

TEST(StreamProtocol, NakGapOffABatchBoundaryIsAProtocolError) {
  Stream r(plan(10, 4), 100);
  r.send(T0);
  r.proto.on_frame(nak(2, WIRE_NAK_GAP, 5), at(2));
  ASSERT_EQ(r.proto.state(), StreamState::failed);
  EXPECT_EQ(r.proto.error()->kind, ErrorKind::protocol);
  EXPECT_EQ(r.proto.error()->message,
            "board NAK GAP expects sample index 5, which is no batch boundary of this run (batch 10 samples); link test line");
}

TEST(StreamProtocol, NakStaleEndsTheRunOnlyForABatchWithoutOutput) {
  Stream r(plan(10, 4), 100);
  r.send(T0);
  r.proto.on_frame(filtered(1, r.in, 0, 10), at(1));
  r.proto.on_frame(nak(1, WIRE_NAK_STALE, 40), at(2));  // batch 0 is held: nothing lost
  EXPECT_EQ(r.proto.state(), StreamState::running);
  r.proto.on_frame(nak(2, WIRE_NAK_STALE, 40), at(3));  // batch 1's output is gone for good
  ASSERT_EQ(r.proto.state(), StreamState::failed);
  EXPECT_EQ(r.proto.error()->kind, ErrorKind::protocol);
  EXPECT_EQ(r.proto.error()->message,
            "board cannot replay SAMPLES at sample index 10 (older than its reply cache); link test line");
  EXPECT_EQ(r.proto.stats(at(3)).naks_stale, 2u);
}

// ---- the retransmit timer ----------------------------------------------------------------------

TEST(RetransmitTimer, FollowsRfc6298) {
  RetransmitTimer t(1000, 40, 1000, true);
  EXPECT_EQ(t.rto_ms(), 1000);  // initial value until the first measurement (2.1)
  t.on_rtt_sample(100);         // 2.2: SRTT 100, RTTVAR 50, RTO = 100 + max(G, 4 * 50) = 300
  EXPECT_DOUBLE_EQ(t.srtt_ms(), 100);
  EXPECT_DOUBLE_EQ(t.rttvar_ms(), 50);
  EXPECT_DOUBLE_EQ(t.rto_ms(), 300);
  t.on_rtt_sample(200);  // 2.3: RTTVAR = 3/4 * 50 + 1/4 * |100 - 200| = 62.5, SRTT = 7/8 * 100 + 1/8 * 200 = 112.5
  EXPECT_DOUBLE_EQ(t.rttvar_ms(), 62.5);
  EXPECT_DOUBLE_EQ(t.srtt_ms(), 112.5);
  EXPECT_DOUBLE_EQ(t.rto_ms(), 112.5 + 4 * 62.5);
}

TEST(RetransmitTimer, GranularityFloorAndCap) {
  RetransmitTimer g(1000, 0, 1000, true);
  g.on_rtt_sample(2);  // SRTT 2, RTTVAR 1: 4 * RTTVAR = 4 < G = 10, so RTO = 2 + 10
  EXPECT_DOUBLE_EQ(g.rto_ms(), 12);
  RetransmitTimer floor(1000, 40, 1000, true);
  floor.on_rtt_sample(2);
  EXPECT_DOUBLE_EQ(floor.rto_ms(), 40);
  RetransmitTimer cap(1000, 40, 1000, true);
  cap.on_rtt_sample(600);  // 600 + 1200 > 1000
  EXPECT_DOUBLE_EQ(cap.rto_ms(), 1000);
  RetransmitTimer fixed(250, 40, 1000, false);
  fixed.on_rtt_sample(2);
  EXPECT_DOUBLE_EQ(fixed.rto_ms(), 250);
}

TEST(StreamProtocol, RetransmitTimeoutGoesBackN) {
  Stream r(plan(10, 2), 100);
  r.send(T0);
  EXPECT_EQ(r.proto.next_deadline(), at(1000));
  r.proto.on_tick(at(1000));  // not yet: the timer fires strictly after RTO
  EXPECT_TRUE(r.send(at(1000)).empty());
  r.proto.on_tick(at(1000.5));
  const auto resent = r.send(at(1000.5));
  ASSERT_EQ(r.firsts(resent), (Firsts{0, 10}));
  EXPECT_EQ(resent[0].seq, 3u);
  const LinkStats s = r.proto.stats(at(1001));
  EXPECT_EQ(s.timeouts, 1u);
  EXPECT_EQ(s.retransmits, 2u);
  // No exponential back-off: the next expiry is one RTO after the resend.
  EXPECT_EQ(r.proto.next_deadline(), at(2000.5));
}

TEST(StreamProtocol, TimerRestartsOnInOrderProgress_Rfc6298_5_3) {
  Stream r(plan(10, 2), 100);
  r.send(T0);                                          // batches 0 and 1 at 0 ms
  r.proto.on_frame(filtered(1, r.in, 0, 10), at(900));  // batch 0 answered at 900 ms
  r.send(at(900));                                     // batch 2
  // Batch 1, now the oldest, is timed from the progress at 900 ms, not from its send at 0.
  EXPECT_EQ(r.proto.next_deadline(), at(1900));
  r.proto.on_tick(at(1000.5));
  EXPECT_EQ(r.proto.stats(at(1000.5)).timeouts, 0u);
  r.proto.on_tick(at(1900.5));
  EXPECT_EQ(r.proto.stats(at(1900.5)).timeouts, 1u);
  EXPECT_EQ(r.firsts(r.send(at(1900.5))), (Firsts{10, 20}));
}

TEST(StreamProtocol, AdaptiveTimeoutFollowsTheMeasuredRoundTrip) {
  StreamPlan p = plan(10, 1);
  p.adaptive_timeout = true;
  Stream r(p, 100);
  auto t = r.send(T0);
  EXPECT_DOUBLE_EQ(r.proto.rto_ms(), 1000);
  r.proto.on_frame(filtered(t[0].seq, r.in, 0, 10), at(100));  // RTT 100: RTO 300 (as above)
  EXPECT_DOUBLE_EQ(r.proto.rto_ms(), 300);
  // The RTT runs from the end of the write (on_sent), not from when the frame was handed out.
  auto tx = r.proto.next_transmission(at(100));
  ASSERT_TRUE(tx);
  r.proto.on_sent(*tx, at(150));  // the write took 50 ms
  r.proto.on_frame(filtered(tx->seq, r.in, 10, 10), at(250));  // RTT 100 again
  // RTTVAR = 3/4 * 50 + 0 = 37.5, SRTT 100: RTO = 100 + 150
  EXPECT_DOUBLE_EQ(r.proto.rto_ms(), 250);
  EXPECT_EQ(r.proto.stats(at(250)).rtt_count, 2u);
  EXPECT_DOUBLE_EQ(r.proto.stats(at(250)).rtt_max_ms, 100);
}

TEST(StreamProtocol, GivesUpAfterMaxTransmissionsOfOneBatch) {
  StreamPlan p = plan(10, 1);
  p.frame_timeout_ms = 100;
  p.max_transmissions = 3;
  Stream r(p, 100);
  r.send(T0);
  r.proto.on_tick(at(100.5));
  ASSERT_EQ(r.send(at(100.5)).size(), 1u);  // second transmission
  r.proto.on_tick(at(201));
  ASSERT_EQ(r.send(at(201)).size(), 1u);  // third
  r.proto.on_tick(at(301.5));
  ASSERT_EQ(r.proto.state(), StreamState::failed);
  EXPECT_EQ(r.proto.error()->kind, ErrorKind::timeout);
  EXPECT_EQ(r.proto.error()->message,
            "board not answering: SAMPLES at sample index 0 sent 3 times without a reply; link test line");
}

// ---- link and run timeouts ------------------------------------------------------------------

TEST(StreamProtocol, LinkTimeoutWhenNoValidFrameArrives) {
  StreamPlan p = plan(10, 2);
  p.link_timeout_ms = 500;
  p.frame_timeout_ms = 100;
  p.max_transmissions = 1000;
  Stream r(p, 100);
  r.send(T0);
  // Resends every 100 ms do not restart the link timer: only frames from the board do, and any
  // valid frame shows the board is alive.
  bool acked = false;
  for (double t = 100.5; t < 800; t += 100.5) {
    if (t > 300 && !acked) {
      r.proto.on_frame(ack(77, WIRE_RESET), at(300));
      acked = true;
    }
    r.proto.on_tick(at(t));
    r.send(at(t));
  }
  EXPECT_EQ(r.proto.state(), StreamState::running);
  EXPECT_EQ(r.proto.next_deadline(), at(800));
  r.proto.on_tick(at(800.5));
  ASSERT_EQ(r.proto.state(), StreamState::failed);
  EXPECT_EQ(r.proto.error()->kind, ErrorKind::timeout);
  EXPECT_EQ(r.proto.error()->message,
            "board stopped answering: no valid frame for 500 ms; output complete through sample index 0 of 100; "
            "link test line");
}

TEST(StreamProtocol, RunTimeoutIsAnOverallDeadline) {
  StreamPlan p = plan(10, 1);
  p.run_timeout_ms = 2000;
  Stream r(p, 100);
  for (int k = 0; k < 3; ++k) {
    const auto t = r.send(at(600 * k));
    ASSERT_EQ(t.size(), 1u);
    r.proto.on_frame(filtered(t[0].seq, r.in, t[0].first_index, 10), at(600 * k + 500));
  }
  r.send(at(1800));
  r.proto.on_tick(at(2000));
  EXPECT_EQ(r.proto.state(), StreamState::running);
  r.proto.on_tick(at(2000.5));
  ASSERT_EQ(r.proto.state(), StreamState::failed);
  EXPECT_EQ(r.proto.error()->message,
            "run timeout: 2000 ms elapsed with output complete through sample index 30; link test line");
}

TEST(StreamProtocol, ProgressTimeoutWhenTheBoardAnswersButTheOutputDoesNotGrow) {
  StreamPlan p = plan(10, 2);
  p.progress_timeout_ms = 500;
  p.max_transmissions = 1000;
  Stream r(p, 100);
  auto sent = r.send(T0);
  // Every window is answered with NAK GAP 0: the board is alive (the link timer keeps resting),
  // but batch 0 never gets through.
  for (int k = 0; k < 5; ++k) {
    r.proto.on_frame(nak(sent.back().seq, WIRE_NAK_GAP, 0), at(50 + 100 * k));
    sent = r.send(at(50 + 100 * k));
    ASSERT_EQ(r.firsts(sent), (Firsts{0, 10}));
  }
  EXPECT_EQ(r.proto.next_deadline(), at(500));  // from the start of the wait, not from the last frame
  r.proto.on_tick(at(500));
  EXPECT_EQ(r.proto.state(), StreamState::running);
  r.proto.on_tick(at(500.5));
  ASSERT_EQ(r.proto.state(), StreamState::failed);
  EXPECT_EQ(r.proto.error()->kind, ErrorKind::timeout);
  EXPECT_EQ(r.proto.error()->message,
            "no progress: no new output for 500 ms; output complete through sample index 0 of 100 "
            "(10 retransmissions so far); link test line");
}

TEST(StreamProtocol, ProgressTimeoutRestartsWithEveryAdvanceHoweverLongTheRun) {
  StreamPlan p = plan(10, 1);
  p.progress_timeout_ms = 500;
  Stream r(p, 100);
  // A batch every 400 ms: 4 s in all, eight times the bound, and never a stall.
  for (int k = 0; k < 10; ++k) {
    const auto t = r.send(at(400 * k));
    ASSERT_EQ(t.size(), 1u);
    EXPECT_EQ(r.proto.next_deadline(), at(400 * k + 500));
    r.proto.on_tick(at(400 * k + 399));
    ASSERT_EQ(r.proto.state(), StreamState::running);
    r.proto.on_frame(filtered(t[0].seq, r.in, t[0].first_index, 10), at(400 * k + 400));
  }
  EXPECT_EQ(r.proto.state(), StreamState::complete);
}

TEST(StreamProtocol, ProgressTimerRestsWhileNoReplyIsAwaited) {
  StreamPlan p = plan(10, 4);
  p.pacing_samples_per_s = 10;  // a batch every second
  p.progress_timeout_ms = 500;
  Stream r(p, 20);
  r.send(T0);
  r.proto.on_frame(filtered(1, r.in, 0, 10), at(5));
  r.proto.on_tick(at(900));
  EXPECT_EQ(r.proto.state(), StreamState::running);
  r.send(at(1000));  // batch 1: the wait starts now
  EXPECT_EQ(r.proto.next_deadline(), at(1500));
  r.proto.on_tick(at(1500.5));
  ASSERT_EQ(r.proto.state(), StreamState::failed);
  EXPECT_NE(r.proto.error()->message.find("no progress"), std::string::npos) << r.proto.error()->message;
}

// ---- board resets ------------------------------------------------------------------------------

TEST(StreamProtocol, UnsolicitedBootHelloWithANewBootCountIsAReset) {
  Stream r(plan(10, 4), 100);
  r.send(T0);
  r.proto.on_frame(filtered(1, r.in, 0, 10), at(1));
  r.proto.on_frame(hello(0, 2), at(3));
  ASSERT_EQ(r.proto.state(), StreamState::failed);
  EXPECT_EQ(r.proto.error()->kind, ErrorKind::board_reset);
  EXPECT_EQ(r.proto.error()->message,
            "board reset detected at sample index 10 (unsolicited boot HELLO, boot_count 1 -> 2); the run stopped "
            "there (output valid through sample index 10); link test line");
  EXPECT_EQ(r.proto.boot_count(), 2u);
  const LinkStats s = r.proto.stats(at(3));
  EXPECT_EQ(s.board_resets, 1u);
  EXPECT_EQ(s.samples_done, 10u);
  ASSERT_EQ(s.events.size(), 1u);
  EXPECT_EQ(s.events[0], "board reset detected at sample index 10 (unsolicited boot HELLO, boot_count 1 -> 2)");
  // Nothing more goes out, and later frames change nothing.
  EXPECT_FALSE(r.proto.next_transmission(at(4)));
  r.proto.on_frame(filtered(2, r.in, 10, 10), at(4));
  EXPECT_EQ(r.proto.samples_done(), 10u);
}

// The line is an ordered byte stream: whatever the board sent before its HELLO reply arrived before
// it, so a boot HELLO during the stream is a new boot, also when its boot_count did not move (a
// board whose counter is not kept across a reset must not hide the reboot).
TEST(StreamProtocol, UnsolicitedBootHelloWithTheSameBootCountIsAResetToo) {
  Stream r(plan(10, 4), 100);
  r.send(T0);
  r.proto.on_frame(filtered(1, r.in, 0, 10), at(1));
  r.proto.on_frame(hello(0, 1), at(2));
  ASSERT_EQ(r.proto.state(), StreamState::failed);
  EXPECT_EQ(r.proto.error()->kind, ErrorKind::board_reset);
  const LinkStats s = r.proto.stats(at(2));
  EXPECT_EQ(s.board_resets, 1u);
  ASSERT_EQ(s.events.size(), 1u);
  EXPECT_EQ(s.events[0], "board reset detected at sample index 10 (unsolicited boot HELLO, boot_count 1 unchanged)");
}

TEST(StreamProtocol, ErrorNotConfiguredIsAReset) {
  Stream r(plan(10, 4), 100);
  r.send(T0);
  r.proto.on_frame(error(1, WIRE_ERR_NOT_CONFIGURED, 0), at(1));
  ASSERT_EQ(r.proto.state(), StreamState::failed);
  EXPECT_EQ(r.proto.error()->kind, ErrorKind::board_reset);
  EXPECT_EQ(r.proto.stats(at(1)).events.at(0),
            "board reset detected at sample index 0 (the board answered ERROR NOT_CONFIGURED: it lost its configuration)");
  EXPECT_EQ(r.proto.boot_count(), 1u);
}

TEST(StreamProtocol, RestartAfterAResetStreamsAgainFromSampleZero) {
  StreamPlan p = plan(10, 2);
  p.restart_on_board_reset = true;
  p.max_restarts = 1;
  Stream r(p, 30);
  r.send(T0);                                          // seqs 1, 2
  r.proto.on_frame(filtered(1, r.in, 0, 10), at(1));
  r.proto.on_frame(hello(0, 2), at(2));
  ASSERT_EQ(r.proto.state(), StreamState::restart_needed);
  EXPECT_FALSE(r.proto.next_transmission(at(2)));  // the session reconfigures the board first
  r.seqs.next();                                   // ... with control requests (seqs 3, 4)
  r.seqs.next();
  r.proto.restart(at(10), 2);
  ASSERT_EQ(r.proto.state(), StreamState::running);
  EXPECT_EQ(r.proto.samples_done(), 0u);
  const auto again = r.send(at(10));
  ASSERT_EQ(r.firsts(again), (Firsts{0, 10}));
  EXPECT_EQ(again[0].seq, 5u);
  // A late reply to the last attempt is no output of this one.
  r.proto.on_frame(filtered(2, r.in, 10, 10, 0xdeadbeef), at(11));
  EXPECT_EQ(r.out[10], 0u);
  r.proto.on_frame(filtered(5, r.in, 0, 10), at(12));
  r.proto.on_frame(filtered(6, r.in, 10, 10), at(12));
  const auto last = r.send(at(12));
  r.proto.on_frame(filtered(last.at(0).seq, r.in, 20, 10), at(13));
  ASSERT_EQ(r.proto.state(), StreamState::complete);
  EXPECT_TRUE(r.output_matches(0, 30));
  const LinkStats s = r.proto.stats(at(13));
  EXPECT_EQ(s.board_resets, 1u);
  EXPECT_EQ(s.restarts, 1u);
  EXPECT_EQ(s.samples, 30u);  // counted afresh from sample 0
  EXPECT_EQ(s.unexpected_frames, 1u);
  ASSERT_EQ(s.events.size(), 1u);
  EXPECT_EQ(s.events[0],
            "board reset detected at sample index 10 (unsolicited boot HELLO, boot_count 1 -> 2); reconfigured, RESET, "
            "restarted from sample 0");
}

TEST(StreamProtocol, ResetsBeyondMaxRestartsEndTheRun) {
  StreamPlan p = plan(10, 2);
  p.restart_on_board_reset = true;
  p.max_restarts = 1;
  Stream r(p, 30);
  r.send(T0);
  r.proto.on_frame(hello(0, 2), at(1));
  r.proto.restart(at(2), 2);
  r.send(at(2));
  r.proto.on_frame(hello(0, 3), at(3));
  ASSERT_EQ(r.proto.state(), StreamState::failed);
  EXPECT_EQ(r.proto.error()->kind, ErrorKind::board_reset);
  EXPECT_EQ(r.proto.stats(at(3)).board_resets, 2u);
}

TEST(StreamProtocol, FailedReconfigurationNamesTheResetSample) {
  StreamPlan p = plan(10, 2);
  p.restart_on_board_reset = true;
  Stream r(p, 30);
  r.send(T0);
  r.proto.on_frame(filtered(1, r.in, 0, 10), at(1));
  r.proto.on_frame(error(2, WIRE_ERR_NOT_CONFIGURED, 0), at(2));
  ASSERT_EQ(r.proto.state(), StreamState::restart_needed);
  r.proto.restart_failed(make_error(ErrorKind::timeout, "no reply to CONFIGURE"));
  ASSERT_EQ(r.proto.state(), StreamState::failed);
  EXPECT_EQ(r.proto.error()->kind, ErrorKind::timeout);
  EXPECT_EQ(r.proto.error()->message, "after a board reset at sample index 10: no reply to CONFIGURE");
}

// ---- board errors and I/O failures --------------------------------------------------------------

TEST(StreamProtocol, NumericFaultIsRecordedNotFatal) {
  Stream r(plan(10, 4), 100);
  r.send(T0);
  r.proto.on_frame(filtered(2, r.in, 10, 10), at(1));
  r.proto.on_frame(error(2, WIRE_ERR_NUMERIC, 0x4), at(1));
  r.proto.on_frame(error(3, WIRE_ERR_NUMERIC, 0x1), at(2));
  EXPECT_EQ(r.proto.state(), StreamState::running);
  const LinkStats s = r.proto.stats(at(2));
  EXPECT_EQ(s.board_numeric_flags, 0x5u);
  ASSERT_EQ(s.events.size(), 1u);
  EXPECT_EQ(s.events[0], "board latched numeric fault flags 0x00000004 at batch from sample index 10");
}

TEST(StreamProtocol, OtherBoardErrorsEndTheRun) {
  Stream r(plan(10, 4), 100);
  r.send(T0);
  r.proto.on_frame(error(3, WIRE_ERR_BAD_MESSAGE, 4), at(1));
  ASSERT_EQ(r.proto.state(), StreamState::failed);
  EXPECT_EQ(r.proto.error()->kind, ErrorKind::protocol);
  EXPECT_EQ(r.proto.error()->message, "board answered ERROR BAD_MESSAGE (detail 4) at sample index 20; link test line");
}

TEST(StreamProtocol, IoFailuresNameTheSampleIndex) {
  Stream closed(plan(10, 4), 100);
  closed.send(T0);
  closed.proto.on_frame(filtered(1, closed.in, 0, 10), at(1));
  closed.proto.on_read_failed(IoResult::closed("EOF"));
  ASSERT_EQ(closed.proto.state(), StreamState::failed);
  EXPECT_EQ(closed.proto.error()->kind, ErrorKind::closed);
  EXPECT_EQ(closed.proto.error()->message, "board link closed (EOF) at sample index 10; link test line");

  Stream blocked(plan(10, 4), 100);
  auto t = blocked.proto.next_transmission(T0);
  ASSERT_TRUE(t);
  blocked.proto.on_write_failed(*t, IoResult::timed_out(3), 2000);
  ASSERT_EQ(blocked.proto.state(), StreamState::failed);
  EXPECT_EQ(blocked.proto.error()->kind, ErrorKind::timeout);
  EXPECT_EQ(blocked.proto.error()->message,
            "writing SAMPLES at sample index 0 failed: line blocked for 2000 ms; link test line");
}

// ---- pacing --------------------------------------------------------------------------------------

TEST(StreamProtocol, PacedBatchesGoOutNoEarlierThanTheirDueTime) {
  StreamPlan p = plan(10, 4);
  p.pacing_samples_per_s = 1000;  // batch k (first_index 10 k) is due at 10 k ms
  Stream r(p, 100);
  ASSERT_EQ(r.firsts(r.send(T0)), (Firsts{0}));
  EXPECT_EQ(r.proto.next_transmission_time(), at(10));
  EXPECT_TRUE(r.send(at(9.999)).empty());
  ASSERT_EQ(r.firsts(r.send(at(10))), (Firsts{10}));
  // Late by 25 ms: everything due by then goes out at once, the rest waits.
  ASSERT_EQ(r.firsts(r.send(at(35))), (Firsts{20, 30}));
  EXPECT_EQ(r.proto.next_transmission_time(), LinkTime::max());  // window full
}

TEST(StreamProtocol, PacingDoesNotHoldBackResends) {
  StreamPlan p = plan(10, 4);
  p.pacing_samples_per_s = 1000;
  Stream r(p, 100);
  r.send(T0);
  r.send(at(10));                                  // batches 0, 1 out
  r.proto.on_frame(nak(2, WIRE_NAK_GAP, 0), at(12));  // batch 0 was lost
  EXPECT_EQ(r.firsts(r.send(at(12))), (Firsts{0, 10}));  // at once; batch 2 is due only at 20 ms
  EXPECT_EQ(r.proto.next_transmission_time(), at(20));
}

TEST(StreamProtocol, OverrunsCountRepliesLaterThanTheDeadline) {
  StreamPlan p = plan(10, 1);
  p.pacing_samples_per_s = 1000;  // the deadline defaults to the window's span: 1 x 10 samples / 1000 per s = 10 ms
  Stream r(p, 30);
  EXPECT_DOUBLE_EQ(r.proto.stats(T0).overrun_deadline_ms, 10);
  StreamPlan wide = plan(10, 4);
  wide.pacing_samples_per_s = 1000;
  EXPECT_DOUBLE_EQ(Stream(wide, 30).proto.stats(T0).overrun_deadline_ms, 40);
  r.send(T0);
  r.proto.on_frame(filtered(1, r.in, 0, 10), at(4));    // due 0: 4 ms late
  r.send(at(10));
  r.proto.on_frame(filtered(2, r.in, 10, 10), at(25));  // due 10: 15 ms late, an overrun
  r.send(at(25));
  r.proto.on_frame(filtered(3, r.in, 20, 10), at(30));  // due 20: 10 ms late, on the deadline
  ASSERT_EQ(r.proto.state(), StreamState::complete);
  const LinkStats s = r.proto.stats(at(30));
  EXPECT_EQ(s.overruns, 1u);
  EXPECT_DOUBLE_EQ(s.worst_lateness_ms, 15);
  EXPECT_DOUBLE_EQ(s.pacing_samples_per_s, 1000);
}

TEST(StreamProtocol, StatedOverrunDeadline) {
  StreamPlan p = plan(10, 4);
  p.pacing_samples_per_s = 1000;
  p.overrun_deadline_ms = 3;
  Stream r(p, 10);
  r.send(T0);
  r.proto.on_frame(filtered(1, r.in, 0, 10), at(4));
  const LinkStats s = r.proto.stats(at(4));
  EXPECT_EQ(s.overruns, 1u);
  EXPECT_DOUBLE_EQ(s.overrun_deadline_ms, 3);
}

// ---- blame: late because of the link, or because of the board ----------------------------------

TEST(StreamProtocol, LateBatchesTheRepairDelayedAreTheLinks) {
  StreamPlan p = plan(10, 2);
  p.pacing_samples_per_s = 1000;  // batch k due at 10 k ms; deadline 2 x 10 / 1000 s = 20 ms
  Stream r(p, 40);
  ASSERT_EQ(r.firsts(r.send(T0)), (Firsts{0}));       // batch 0, seq 1
  ASSERT_EQ(r.firsts(r.send(at(10))), (Firsts{10}));  // batch 1, seq 2
  r.proto.on_frame(nak(2, WIRE_NAK_GAP, 0), at(11));  // the board never got batch 0
  const auto resent = r.send(at(11));                 // go-back-N: seqs 3 and 4
  ASSERT_EQ(r.firsts(resent), (Firsts{0, 10}));
  r.proto.on_frame(filtered(resent[0].seq, r.in, 0, 10), at(40));   // batch 0: 40 ms late, by a resend
  const auto b2 = r.send(at(40));
  ASSERT_EQ(r.firsts(b2), (Firsts{20}));                             // due at 20, held by the full window
  r.proto.on_frame(filtered(resent[1].seq, r.in, 10, 10), at(41));  // batch 1: 31 ms late, by a resend
  const auto b3 = r.send(at(41));
  ASSERT_EQ(r.firsts(b3), (Firsts{30}));
  // Batch 2 went out once, 20 ms after its due time: the window opened only when batch 0, which
  // the link delayed, came in. 22 ms late, and the board answered in 2 ms: the link's.
  r.proto.on_frame(filtered(b2[0].seq, r.in, 20, 10), at(42));
  r.proto.on_frame(filtered(b3[0].seq, r.in, 30, 10), at(43));  // 13 ms: on time
  ASSERT_EQ(r.proto.state(), StreamState::complete);
  const LinkStats s = r.proto.stats(at(43));
  EXPECT_EQ(s.link_overruns, 3u);
  EXPECT_EQ(s.overruns, 0u);
  EXPECT_DOUBLE_EQ(s.link_worst_lateness_ms, 40);
  EXPECT_DOUBLE_EQ(s.worst_lateness_ms, 0);  // no batch the link left alone was late at all
  EXPECT_EQ(s.to_json()["link_overruns"], 3);
  EXPECT_EQ(s.to_json()["link_worst_lateness_ms"], 40.0);
}

TEST(StreamProtocol, ABatchLaterThanTheOneBeforeItAfterARepairIsTheBoards) {
  StreamPlan p = plan(10, 1);
  p.pacing_samples_per_s = 1000;  // deadline 10 ms
  p.frame_timeout_ms = 30;
  Stream r(p, 30);
  r.send(T0);                    // batch 0, seq 1: lost
  r.proto.on_tick(at(30.5));     // retransmit timeout
  const auto again = r.send(at(30.5));
  ASSERT_EQ(r.firsts(again), (Firsts{0}));
  r.proto.on_frame(filtered(again[0].seq, r.in, 0, 10), at(35));  // 35 ms late: the link's
  const auto b1 = r.send(at(35));
  // Batch 1, due at 10, went out at 35 behind the repair, but the board then took 25 ms, more
  // than the deadline by itself: the board's.
  r.proto.on_frame(filtered(b1[0].seq, r.in, 10, 10), at(60));
  const auto b2 = r.send(at(60));
  r.proto.on_frame(filtered(b2[0].seq, r.in, 20, 10), at(62));    // due 20: 42 ms, held by the board's batch 1
  ASSERT_EQ(r.proto.state(), StreamState::complete);
  const LinkStats s = r.proto.stats(at(62));
  EXPECT_EQ(s.link_overruns, 1u);
  EXPECT_EQ(s.overruns, 2u);
  EXPECT_DOUBLE_EQ(s.link_worst_lateness_ms, 35);
  EXPECT_DOUBLE_EQ(s.worst_lateness_ms, 50);
}

TEST(StreamProtocol, ASpuriousResendDoesNotTakeTheBlameFromASlowBoard) {
  StreamPlan p = plan(10, 1);
  p.pacing_samples_per_s = 1000;  // deadline 10 ms
  p.frame_timeout_ms = 30;
  Stream r(p, 10);
  const auto first = r.send(T0);
  r.proto.on_tick(at(30.5));  // the board is slow, not deaf: the timer resends anyway
  const auto second = r.send(at(30.5));
  ASSERT_EQ(second.size(), 1u);
  r.proto.on_frame(filtered(first[0].seq, r.in, 0, 10), at(40));  // the reply to the FIRST transmission
  ASSERT_EQ(r.proto.state(), StreamState::complete);
  const LinkStats s = r.proto.stats(at(40));
  EXPECT_EQ(s.retransmits, 1u);
  EXPECT_EQ(s.overruns, 1u);
  EXPECT_EQ(s.link_overruns, 0u);
  EXPECT_DOUBLE_EQ(s.worst_lateness_ms, 40);
}

TEST(StreamProtocol, AReplyLostAndProvedByALaterOneMakesItsBatchTheLinks) {
  StreamPlan p = plan(10, 2);
  p.pacing_samples_per_s = 1000;  // deadline 20 ms
  Stream r(p, 20);
  const auto b0 = r.send(T0);
  const auto b1 = r.send(at(10));
  // Batch 0's reply was lost; batch 1's arrives (in order: batch 0's request got through).
  r.proto.on_frame(filtered(b1[0].seq, r.in, 10, 10), at(25));
  const auto resent = r.send(at(25));
  ASSERT_EQ(r.firsts(resent), (Firsts{0}));
  r.proto.on_frame(filtered(resent[0].seq, r.in, 0, 10), at(26));  // 26 ms late, from the board's cache
  ASSERT_EQ(r.proto.state(), StreamState::complete);
  const LinkStats s = r.proto.stats(at(26));
  EXPECT_EQ(s.link_overruns, 1u);  // batch 0
  EXPECT_EQ(s.overruns, 0u);
  EXPECT_DOUBLE_EQ(s.link_worst_lateness_ms, 26);
  EXPECT_DOUBLE_EQ(s.worst_lateness_ms, 15);  // batch 1: its own reply, on time
  (void)b0;
}

// The case a rule "less late than the batch before" got wrong: the batch before came in early
// (out of order: only batch 0's reply was lost), so the batches the window held for batch 0's
// repair were later than it, and were blamed on the board.
TEST(StreamProtocol, BatchesTheWindowHeldForARepairAreTheLinksThoughTheOneBeforeCameEarly) {
  StreamPlan p = plan(10, 2);
  p.pacing_samples_per_s = 1000;  // deadline 20 ms
  Stream r(p, 40);
  r.send(T0);
  const auto b1 = r.send(at(10));
  r.proto.on_frame(filtered(b1[0].seq, r.in, 10, 10), at(12));  // batch 1: 2 ms late; batch 0's reply lost
  const auto resent = r.send(at(12));
  ASSERT_EQ(r.firsts(resent), (Firsts{0}));
  r.proto.on_frame(filtered(resent[0].seq, r.in, 0, 10), at(45));  // batch 0: 45 ms late, by a resend
  const auto held = r.send(at(45));  // the window opens: batches 2 and 3, due at 20 and 30
  ASSERT_EQ(r.firsts(held), (Firsts{20, 30}));
  r.proto.on_frame(filtered(held[0].seq, r.in, 20, 10), at(50));  // 30 ms late, answered in 5
  r.proto.on_frame(filtered(held[1].seq, r.in, 30, 10), at(51));  // 21 ms late, answered in 6
  ASSERT_EQ(r.proto.state(), StreamState::complete);
  const LinkStats s = r.proto.stats(at(51));
  EXPECT_EQ(s.link_overruns, 3u);
  EXPECT_EQ(s.overruns, 0u);
  EXPECT_DOUBLE_EQ(s.link_worst_lateness_ms, 45);
  EXPECT_DOUBLE_EQ(s.worst_lateness_ms, 2);
}

TEST(StreamProtocol, UnpacedRunsReportNoLateness) {
  Stream r(plan(10, 1), 10);
  r.send(T0);
  r.proto.on_frame(filtered(1, r.in, 0, 10), at(900));
  const LinkStats s = r.proto.stats(at(900));
  EXPECT_EQ(s.overruns, 0u);
  EXPECT_EQ(s.worst_lateness_ms, 0);
  EXPECT_EQ(s.pacing_samples_per_s, 0);
  EXPECT_EQ(s.overrun_deadline_ms, 0);
}

TEST(StreamProtocol, LinkTimerRestsWhileNoReplyIsAwaited) {
  StreamPlan p = plan(10, 4);
  p.pacing_samples_per_s = 10;  // a batch every second
  p.link_timeout_ms = 500;
  Stream r(p, 30);
  r.send(T0);
  r.proto.on_frame(filtered(1, r.in, 0, 10), at(5));
  EXPECT_EQ(r.proto.next_deadline(), LinkTime::max());  // nothing outstanding, no timer runs
  r.proto.on_tick(at(900));
  EXPECT_EQ(r.proto.state(), StreamState::running);
  r.send(at(1000));  // batch 1: the host waits for a reply from now on
  EXPECT_EQ(r.proto.next_deadline(), at(1500));
  r.proto.on_tick(at(1400));
  EXPECT_EQ(r.proto.state(), StreamState::running);
  r.proto.on_tick(at(1500.5));
  ASSERT_EQ(r.proto.state(), StreamState::failed);
  EXPECT_NE(r.proto.error()->message.find("stopped answering"), std::string::npos) << r.proto.error()->message;
}

// ---- control requests ---------------------------------------------------------------------------

TEST(ControlRequest, AcceptsTheReplyToAnyTry) {
  wire_frame f{};
  wire_pack_empty(&f, WIRE_RESET);
  ControlRequest req(f, "RESET");
  SeqCounter seqs;
  req.next_try(seqs);  // seq 1: its reply is late
  const auto second = req.next_try(seqs);
  FrameDecoder dec;
  dec.push(second, [&](int rc, wire_frame& g) {
    EXPECT_EQ(rc, WIRE_OK);
    EXPECT_EQ(g.seq, 2u);
    EXPECT_EQ(g.type, unsigned{WIRE_RESET});
  });
  EXPECT_FALSE(req.on_frame(WIRE_OK, ack(77, WIRE_RESET)));  // someone else's
  EXPECT_FALSE(req.on_frame(WIRE_E_CRC, ack(1, WIRE_RESET)));  // broken: ignored
  EXPECT_TRUE(req.on_frame(WIRE_OK, ack(1, WIRE_RESET)));
  ASSERT_TRUE(req.result());
  EXPECT_EQ(req.result()->type, unsigned{WIRE_ACK});
  EXPECT_EQ(req.unexpected_frames(), 1u);
  EXPECT_TRUE(reset_reply(*req.result()));
}

TEST(ControlRequest, ForeignVersionsAreMismatchErrors) {
  wire_frame f{};
  wire_pack_empty(&f, WIRE_HELLO);
  SeqCounter seqs;
  {
    ControlRequest req(f, "HELLO");
    req.next_try(seqs);
    wire_frame header = hello(seqs.last(), 1);
    header.version = 2;  // what the decoder reports with WIRE_E_VERSION
    EXPECT_TRUE(req.on_frame(WIRE_E_VERSION, header));
    ASSERT_FALSE(req.result());
    EXPECT_EQ(req.result().error().kind, ErrorKind::version_mismatch);
    EXPECT_EQ(req.result().error().message,
              "protocol version mismatch: the board speaks wire protocol version 2, this host speaks version 1");
  }
  {
    ControlRequest req(f, "HELLO");
    req.next_try(seqs);
    EXPECT_TRUE(req.on_frame(WIRE_OK, error(seqs.last(), WIRE_ERR_VERSION, 1)));
    EXPECT_EQ(req.result().error().message,
              "protocol version mismatch: the board rejected this host's wire protocol version 1 (answering HELLO)");
  }
  {
    ControlRequest req(f, "HELLO");
    req.next_try(seqs);
    EXPECT_TRUE(req.on_frame(WIRE_OK, hello(0, 4, 3)));  // a boot HELLO in version 3
    EXPECT_NE(req.result().error().message.find("version 3"), std::string::npos);
  }
}

TEST(ControlRequest, BootHelloMeanwhileIsRememberedNotTakenForTheReply) {
  wire_frame f{};
  wire_pack_empty(&f, WIRE_STATUS);
  ControlRequest req(f, "STATUS");
  SeqCounter seqs;
  req.next_try(seqs);
  EXPECT_FALSE(req.on_frame(WIRE_OK, hello(0, 5)));
  EXPECT_FALSE(req.done());
  ASSERT_TRUE(req.boot_count_seen());
  EXPECT_EQ(*req.boot_count_seen(), 5u);
  EXPECT_EQ(req.unexpected_frames(), 0u);
}

TEST(ControlReplies, SayWhatWasWrong) {
  wire_configure cfg{};
  cfg.form = WIRE_FORM_PAPER;
  cfg.p = 2;
  cfg.q = 1;
  auto refused = configure_reply(error(1, WIRE_ERR_BAD_CONFIG, 42), cfg);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().kind, ErrorKind::bad_config);
  EXPECT_EQ(refused.error().message, "the board refused CONFIGURE: ERROR BAD_CONFIG, detail 42 (form 1, p 2, q 1)");
  EXPECT_TRUE(configure_reply(ack(1, WIRE_CONFIGURE), cfg));
  EXPECT_EQ(configure_reply(hello(1, 1), cfg).error().message, "CONFIGURE answered HELLO instead of ACK");
  EXPECT_EQ(reset_reply(hello(1, 1)).error().message, "RESET answered HELLO instead of ACK");
  EXPECT_EQ(hello_reply(ack(1, WIRE_HELLO), "tty x").error().message,
            "handshake on tty x: expected a HELLO reply, got ACK (len 1)");
  EXPECT_EQ(hello_reply(hello(1, 1, 2), "tty x").error().kind, ErrorKind::version_mismatch);
  EXPECT_EQ(hello_reply(hello(1, 9), "tty x")->boot_count, 9u);
  EXPECT_EQ(status_reply(ack(1, WIRE_STATUS)).error().message, "STATUS answered ACK (len 1)");
}

TEST(DescribeFrame, NamesTypeSeqAndPayload) {
  EXPECT_EQ(describe_frame(WIRE_OK, nak(9, WIRE_NAK_GAP, 64)), "NAK seq 9 GAP expected_index 64");
  const auto in = ramp(8);
  EXPECT_EQ(describe_frame(WIRE_OK, filtered(3, in, 0, 8, 0, 77)), "FILTERED seq 3 first_index 0 count 8 cycles 77");
  EXPECT_EQ(describe_frame(WIRE_E_CRC, nak(9, WIRE_NAK_GAP, 64)), "broken frame (CRC error)");
}
