// The link session against tiny fake boards on the in-process loopback (the wire codec is real):
// version mismatch, BAD_CONFIG, a board that never answers, and go-back-N through a lossy line
// against a board whose "filter" has a closed form (out = ~in), so the output is checkable.
#include <atomic>
#include <chrono>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/sinks/stdout_sinks.h>

#include "drivers/fault_injector.hpp"
#include "drivers/frame_io.hpp"
#include "drivers/link_session.hpp"
#include "drivers/log.hpp"
#include "drivers/loopback_transport.hpp"
#include "support.hpp"

using namespace drivers;

namespace {

struct FakeBoardOptions {
  unsigned frame_version = WIRE_PROTOCOL_VERSION;  // version written into every reply header
  unsigned hello_proto_version = WIRE_PROTOCOL_VERSION;
  bool refuse_config = false;
  bool silent = false;
};

// A board that follows docs/protocol.md with the reply cache and go-back-N NAKs; its filter
// is bitwise NOT, an independent closed form for the expected output.
class FakeBoard {
 public:
  // reply_delay_ms: the board spends this long on every SAMPLES frame (a board too slow for the
  // sample rate).
  FakeBoard(std::unique_ptr<Transport> t, FakeBoardOptions o, int reply_delay_ms = 0)
      : t_(std::move(t)), o_(o), reply_delay_ms_(reply_delay_ms) {
    thread_ = std::thread([this] { loop(); });
  }
  ~FakeBoard() {
    stop_ = true;
    thread_.join();
  }
  std::uint64_t filtered_batches() const { return filtered_; }

 private:
  void send(wire_frame& f, unsigned seq) {
    f.version = o_.frame_version;
    f.seq = seq;
    const auto bytes = encode_frame(f);
    (void)t_->write(bytes, 100);
  }
  void loop() {
    wire_hello boot{7, 0x00010002, o_.hello_proto_version, WIRE_FLOAT_C3X, WIRE_MAX_SAMPLES, 4, 1, 75000000};
    wire_frame f{};
    if (!o_.silent) {
      wire_pack_hello(&f, &boot);
      send(f, 0);
    }
    FrameDecoder dec;
    std::vector<std::uint8_t> buf(2048);
    while (!stop_) {
      const IoResult r = t_->read(buf, 10);
      if (r.status != IoStatus::data) {
        if (r.status == IoStatus::closed) return;
        continue;
      }
      if (o_.silent) continue;
      dec.push(std::span<const std::uint8_t>(buf.data(), r.bytes), [&](int rc, wire_frame& in) {
        if (rc != WIRE_OK) return;
        handle(in, boot);
      });
    }
  }
  void handle(const wire_frame& in, const wire_hello& boot) {
    wire_frame f{};
    switch (in.type) {
      case WIRE_HELLO:
        wire_pack_hello(&f, &boot);
        break;
      case WIRE_CONFIGURE: {
        if (o_.refuse_config) {
          wire_error e{WIRE_ERR_BAD_CONFIG, 42};
          wire_pack_error(&f, &e);
        } else {
          configured_ = true;
          next_ = 0;
          wire_ack a{WIRE_CONFIGURE};
          wire_pack_ack(&f, &a);
        }
        break;
      }
      case WIRE_RESET: {
        next_ = 0;
        wire_ack a{WIRE_RESET};
        wire_pack_ack(&f, &a);
        break;
      }
      case WIRE_SAMPLES: {
        wire_samples s{};
        wire_unpack_samples(&in, &s);
        if (reply_delay_ms_ > 0) std::this_thread::sleep_for(std::chrono::milliseconds(reply_delay_ms_));
        if (!configured_) {
          wire_error e{WIRE_ERR_NOT_CONFIGURED, 0};
          wire_pack_error(&f, &e);
        } else if (s.first_index > next_) {
          wire_nak n{WIRE_NAK_GAP, next_};
          wire_pack_nak(&f, &n);
        } else {
          if (s.first_index == next_) {
            next_ += s.count;
            ++filtered_;
          }
          // Replays and fresh batches give the same words: the filter is stateless here.
          wire_filtered out{};
          out.first_index = s.first_index;
          out.count = s.count;
          out.cycles = 100 * s.count;
          for (unsigned i = 0; i < s.count; ++i) out.words[i] = ~s.words[i];
          wire_pack_filtered(&f, &out);
        }
        break;
      }
      default: return;
    }
    send(f, in.seq);
  }

  std::unique_ptr<Transport> t_;
  FakeBoardOptions o_;
  int reply_delay_ms_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  bool configured_ = false;
  std::uint32_t next_ = 0;
  std::atomic<std::uint64_t> filtered_{0};
};

SessionOptions fast_options() {
  SessionOptions o;
  o.request_timeout_ms = 100;
  o.request_tries = 3;
  o.boot_quiet_ms = 20;
  o.frame_timeout_ms = 200;
  o.link_timeout_ms = 1000;
  return o;
}

}  // namespace

TEST(SessionLoopback, VersionMismatchInTheFrameHeaderNamesBothVersions) {
  auto [host, board] = make_loopback_pair();
  FakeBoard fake(std::move(board), FakeBoardOptions{2, 2, false, false});
  LinkSession session(*host, fast_options());
  auto info = session.handshake();
  ASSERT_FALSE(info);
  EXPECT_EQ(info.error().kind, ErrorKind::version_mismatch);
  EXPECT_NE(info.error().message.find("version 2"), std::string::npos) << info.error().message;
  EXPECT_NE(info.error().message.find("version 1"), std::string::npos) << info.error().message;
}

TEST(SessionLoopback, VersionMismatchInTheHelloPayloadNamesBothVersions) {
  auto [host, board] = make_loopback_pair();
  FakeBoard fake(std::move(board), FakeBoardOptions{WIRE_PROTOCOL_VERSION, 3, false, false});
  LinkSession session(*host, fast_options());
  auto info = session.handshake();
  ASSERT_FALSE(info);
  EXPECT_EQ(info.error().kind, ErrorKind::version_mismatch);
  EXPECT_NE(info.error().message.find("version 3"), std::string::npos) << info.error().message;
  EXPECT_NE(info.error().message.find("version 1"), std::string::npos) << info.error().message;
}

TEST(SessionLoopback, HandshakeReportsTheBoard) {
  auto [host, board] = make_loopback_pair();
  FakeBoard fake(std::move(board), FakeBoardOptions{});
  LinkSession session(*host, fast_options());
  auto info = session.handshake();
  ASSERT_TRUE(info) << info.error().message;
  EXPECT_EQ(info->board_id, 7u);
  EXPECT_EQ(info->fw_version, 0x00010002u);
  EXPECT_EQ(info->boot_count, 1u);
}

TEST(SessionLoopback, RefusedConfigurationIsAClearError) {
  auto [host, board] = make_loopback_pair();
  FakeBoard fake(std::move(board), FakeBoardOptions{WIRE_PROTOCOL_VERSION, WIRE_PROTOCOL_VERSION, true, false});
  LinkSession session(*host, fast_options());
  ASSERT_TRUE(session.handshake());
  auto rc = session.configure(drivers_test::paper_config());
  ASSERT_FALSE(rc);
  EXPECT_EQ(rc.error().kind, ErrorKind::bad_config);
  EXPECT_NE(rc.error().message.find("BAD_CONFIG, detail 42"), std::string::npos) << rc.error().message;
}

TEST(SessionLoopback, SilentBoardTimesOutWithinTheRequestBudget) {
  auto [host, board] = make_loopback_pair();
  FakeBoard fake(std::move(board), FakeBoardOptions{WIRE_PROTOCOL_VERSION, WIRE_PROTOCOL_VERSION, false, true});
  LinkSession session(*host, fast_options());
  const auto t0 = std::chrono::steady_clock::now();
  auto info = session.handshake();
  const auto elapsed = std::chrono::steady_clock::now() - t0;
  ASSERT_FALSE(info);
  EXPECT_EQ(info.error().kind, ErrorKind::timeout);
  EXPECT_NE(info.error().message.find("HELLO"), std::string::npos);
  EXPECT_LT(elapsed, std::chrono::seconds(5));  // 3 tries x 100 ms plus the boot drain: no hang
}

TEST(SessionLoopback, StreamsThroughALossyLineWithGoBackN) {
  auto [host, board] = make_loopback_pair();
  DirectionFaults faults;
  faults.drop_frame_p = 0.05;
  faults.corrupt_byte_p = 0.002;
  faults.dup_frame_p = 0.02;
  FaultInjector line(std::move(host), FaultPlan::both(faults), 12345);
  FakeBoard fake(std::move(board), FakeBoardOptions{});
  SessionOptions o = fast_options();
  o.batch_samples = 16;
  o.request_tries = 8;
  LinkSession session(line, o);
  ASSERT_TRUE(session.handshake());
  ASSERT_TRUE(session.configure(drivers_test::paper_config()));
  ASSERT_TRUE(session.reset());
  const auto in = drivers_test::drift_words(5000, 1);
  std::vector<std::uint32_t> out(in.size());
  std::size_t last_progress = 0;
  const auto r = drivers_test::outcome_of(session.stream(in, out, [&](std::size_t done, std::size_t total) {
    EXPECT_GE(done, last_progress);
    EXPECT_EQ(total, in.size());
    last_progress = done;
  }));
  ASSERT_TRUE(r.ok) << r.error->message;
  EXPECT_EQ(r.samples_done, in.size());
  EXPECT_EQ(last_progress, in.size());
  for (std::size_t i = 0; i < in.size(); ++i) ASSERT_EQ(out[i], ~in[i]) << "sample " << i;
  // Every batch was filtered exactly once by the board, whatever was lost on the way.
  EXPECT_EQ(fake.filtered_batches(), (in.size() + 15) / 16);
  EXPECT_GT(r.stats.retransmits, 0u);
  EXPECT_GT(line.from_board_counters().frames_duplicated, 0u);
  EXPECT_GT(r.stats.duplicates, 0u);
  EXPECT_EQ(r.stats.samples, in.size());
}

// Frame traces go through the logging facade's "link" logger at trace level, and nothing is
// logged at the default level.
TEST(SessionLoopback, FrameTracesGoThroughTheLinkLoggerAtTraceLevel) {
  std::ostringstream captured;
  struct Restore {
    ~Restore() {
      logging::set_level(logging::Level::warn);
      logging::set_sink(std::make_shared<spdlog::sinks::stderr_sink_mt>());
    }
  } restore;
  logging::set_sink(std::make_shared<spdlog::sinks::ostream_sink_mt>(captured));
  logging::set_level(logging::Level::trace);

  auto [host, board] = make_loopback_pair();
  FakeBoard fake(std::move(board), FakeBoardOptions{});
  SessionOptions o = fast_options();
  o.request_timeout_ms = 2000;  // one try each: the seqs below are exact
  o.batch_samples = 16;
  LinkSession session(*host, o);
  ASSERT_TRUE(session.handshake());
  ASSERT_TRUE(session.configure(drivers_test::paper_config()));
  ASSERT_TRUE(session.reset());
  const auto in = drivers_test::drift_words(40, 3);
  std::vector<std::uint32_t> out(in.size());
  ASSERT_TRUE(session.stream(in, out));
  const std::string log = captured.str();
  for (const char* line : {"[link] [trace] rx HELLO seq 0", "[link] [trace] tx HELLO seq 1", "[link] [trace] rx HELLO seq 1",
                           "[link] [trace] tx CONFIGURE seq 2", "[link] [trace] rx ACK seq 2", "[link] [trace] tx RESET seq 3",
                           "[link] [trace] tx SAMPLES seq 4 first_index 0 count 16",
                           "[link] [trace] tx SAMPLES seq 6 first_index 32 count 8",
                           "[link] [trace] rx FILTERED seq 5 first_index 16 count 16 cycles 1600"})
    EXPECT_NE(log.find(line), std::string::npos) << line << "\n" << log;

  captured.str("");
  logging::set_level(logging::Level::warn);
  ASSERT_TRUE(session.reset());
  ASSERT_TRUE(session.stream(in, out));
  EXPECT_EQ(captured.str(), "");
}

TEST(Logging, LevelsFromNamesAndTheEnvironment) {
  EXPECT_EQ(logging::parse_level("trace"), logging::Level::trace);
  EXPECT_EQ(logging::parse_level("warn"), logging::Level::warn);
  EXPECT_EQ(logging::parse_level("error"), logging::Level::err);
  EXPECT_EQ(logging::parse_level("off"), logging::Level::off);
  EXPECT_FALSE(logging::parse_level("warning"));  // only the names --log-level documents
  EXPECT_FALSE(logging::parse_level("TRACE"));
  EXPECT_EQ(logging::level_name(logging::Level::err), "error");

  EXPECT_EQ(*logging::level_from_environment(nullptr, nullptr), logging::Level::warn);
  EXPECT_EQ(*logging::level_from_environment("debug", nullptr), logging::Level::debug);
  EXPECT_EQ(*logging::level_from_environment("", nullptr), logging::Level::warn);
  EXPECT_EQ(*logging::level_from_environment(nullptr, "1"), logging::Level::trace);  // the old switch
  EXPECT_EQ(*logging::level_from_environment(nullptr, "0"), logging::Level::warn);
  EXPECT_EQ(*logging::level_from_environment("error", "1"), logging::Level::err);  // RIG_LOG_LEVEL wins
  auto bad = logging::level_from_environment("loud", nullptr);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().kind, ErrorKind::usage);
  EXPECT_EQ(bad.error().message,
            "RIG_LOG_LEVEL=loud is no log level (expected one of trace, debug, info, warn, error, critical, off)");
}

namespace {

// A paced stream of `n` samples in batches of 16 at 2000 samples/s (one batch every 8 ms)
// against a fake board that spends `reply_delay_ms` on each batch.
drivers_test::StreamOutcome paced_run(int reply_delay_ms, unsigned window, std::size_t n, std::vector<std::uint32_t>& in) {
  auto [host, board] = make_loopback_pair();
  FakeBoard fake(std::move(board), FakeBoardOptions{}, reply_delay_ms);
  SessionOptions o = fast_options();
  o.batch_samples = 16;
  o.window_frames = window;
  o.pacing_samples_per_s = 2000;
  LinkSession session(*host, o);
  EXPECT_TRUE(session.handshake());
  EXPECT_TRUE(session.configure(drivers_test::paper_config()));
  EXPECT_TRUE(session.reset());
  in = drivers_test::drift_words(n, 4);
  std::vector<std::uint32_t> out(in.size());
  auto r = drivers_test::outcome_of(session.stream(in, out));
  for (std::size_t i = 0; i < in.size(); ++i) EXPECT_EQ(out[i], ~in[i]) << "sample " << i;
  return r;
}

}  // namespace

// Pacing through the real threads: a board that needs 20 ms for a batch due every 8 ms overruns
// on every batch (batch k answers no earlier than 20 (k + 1) ms, due at 8 k ms: >= 12 k + 20 ms
// late, beyond the 8 ms a window of one batch spans).
TEST(SessionLoopback, PacedStreamCountsABoardTooSlowForTheRate) {
  std::vector<std::uint32_t> in;
  const auto r = paced_run(20, 1, 160, in);
  ASSERT_TRUE(r.ok) << r.error->message;
  EXPECT_EQ(r.stats.pacing_samples_per_s, 2000);
  EXPECT_EQ(r.stats.overrun_deadline_ms, 8);  // the default: window 1 x 16 samples / 2000 per s
  EXPECT_EQ(r.stats.overruns, 10u);
  EXPECT_GE(r.stats.worst_lateness_ms, 12 * 9 + 20);
  EXPECT_GE(r.stats.duration_s, 0.2);  // 10 batches of 20 ms, one after the other
  EXPECT_EQ(r.stats.to_json()["overruns"], 10);
}

TEST(SessionLoopback, PacedStreamSendsNoBatchBeforeItsDueTime) {
  std::vector<std::uint32_t> in;
  const auto r = paced_run(0, 8, 160, in);
  ASSERT_TRUE(r.ok) << r.error->message;
  // The last batch (first_index 144) is due 72 ms after the start: unpaced, this takes ~1 ms.
  EXPECT_GE(r.stats.duration_s, 0.072);
  EXPECT_GT(r.stats.worst_lateness_ms, 0);  // every reply comes after its send, which is not before its due time
  EXPECT_EQ(r.stats.overrun_deadline_ms, 64);  // 8 x 16 / 2000 s
}
