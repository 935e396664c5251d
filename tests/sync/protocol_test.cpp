#include "sync/protocol.h"

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <set>

#include <gtest/gtest.h>

namespace wallsync::sync {
namespace {

constexpr std::int64_t kMin = -kMaxWireValue;  // the widest times the wire carries
constexpr std::int64_t kMax = kMaxWireValue;

NodeFrameRecord sample_record(std::uint32_t node, std::int64_t frame) {
  NodeFrameRecord r;
  r.node = config::NodeId{node};
  r.frame = FrameNumber{frame};
  r.retrace = 1000 + frame;
  r.t_present_ns = 16'666'667 * frame - 5;
  r.t_present_true_ns = kMax - frame;
  r.ms_render = 22.0;
  r.ms_gpu = 0.125;
  r.ms_barrier_wait = 1.5;
  r.ms_vsync_wait = 11.33;
  r.ms_between_presents = 33.33;
  r.ms_until_displayed = 35.0;
  r.missed_retraces = 1;
  r.wake_error_us = -3.25;
  r.t_swap_received_true_ns = kMin + frame;
  return r;
}

// One of every message type, with edge values in the fields.
std::vector<Message> sample_messages() {
  msg::Challenge challenge;
  msg::Auth auth;
  for (std::size_t i = 0; i < kNonceBytes; ++i) {
    challenge.nonce[i] = static_cast<std::uint8_t>(i * 7 + 1);
    auth.mac[i] = static_cast<std::uint8_t>(255 - i);
  }
  return {
      msg::Hello{kProtocolVersion, "lab-wall", "node-a", {"left", "right", ""}},
      challenge,
      auth,
      msg::Welcome{config::NodeId{3}, kMin, 16'666'666'666'667, FrameNumber{42}},
      msg::Refuse{"unknown node \"x\""},
      msg::FrameStart{FrameNumber{7}, 123'456'789, {0.1, -0.25, 1e-300}},
      msg::FrameStart{FrameNumber{8}, -1, {}, true},
      msg::Ready{FrameNumber{9}, {sample_record(0, 8), sample_record(0, 7)}},
      msg::Swap{FrameNumber{9}, kMax, -1},
      msg::TimeRequest{kMin},
      msg::TimeResponse{1, kMax, kMin},
      msg::GenlockReport{5'000'000'000, -8'333'333, 2, -1'000'000, 250'000},
      msg::Quit{""},
      msg::Quit{"replaced", true},
      msg::Quit{"node 'n1' stopped by SIGTERM", false, {sample_record(1, 40)}},
  };
}

std::uint32_t body_length_of(const std::vector<std::uint8_t>& bytes) {
  std::uint32_t n = 0;
  std::memcpy(&n, bytes.data() + 8, 4);  // test machines are little-endian
  return n;
}

void set_body_length(std::vector<std::uint8_t>& bytes, std::uint32_t n) {
  for (int i = 0; i < 4; ++i) bytes[8 + i] = static_cast<std::uint8_t>(n >> (8 * i));
}

std::vector<std::uint8_t> header(std::uint32_t magic, std::uint16_t version, std::uint16_t type,
                                 std::uint32_t length) {
  std::vector<std::uint8_t> h(kHeaderBytes);
  for (int i = 0; i < 4; ++i) h[i] = static_cast<std::uint8_t>(magic >> (8 * i));
  h[4] = static_cast<std::uint8_t>(version);
  h[5] = static_cast<std::uint8_t>(version >> 8);
  h[6] = static_cast<std::uint8_t>(type);
  h[7] = static_cast<std::uint8_t>(type >> 8);
  for (int i = 0; i < 4; ++i) h[8 + i] = static_cast<std::uint8_t>(length >> (8 * i));
  return h;
}

TEST(ProtocolTest, SamplesCoverEveryMessageType) {
  std::set<msg::Type> types;
  for (const auto& m : sample_messages()) types.insert(type_of(m));
  EXPECT_EQ(types.size(), std::variant_size_v<Message>);
  EXPECT_EQ(types.count(msg::Type::kHello), 1u);
  EXPECT_EQ(types.count(msg::Type::kQuit), 1u);
}

TEST(ProtocolTest, EveryMessageRoundTrips) {
  for (const auto& m : sample_messages()) {
    SCOPED_TRACE(type_name(type_of(m)));
    const auto bytes = encode(m);
    EXPECT_EQ(bytes.size(), encoded_size(m));
    auto back = decode_exact(bytes);
    ASSERT_TRUE(back.ok()) << back.error().message;
    EXPECT_EQ(*back, m);
    EXPECT_EQ(encode(*back), bytes);
  }
}

TEST(ProtocolTest, HeaderIsMagicVersionTypeAndBodyLengthLittleEndian) {
  const auto bytes = encode(msg::Swap{FrameNumber{1}, 2, 3});
  ASSERT_EQ(bytes.size(), kHeaderBytes + 24);
  EXPECT_EQ(std::string(bytes.begin(), bytes.begin() + 4), "WSYN");
  EXPECT_EQ(bytes[4], kProtocolVersion);
  EXPECT_EQ(bytes[5], 0);
  EXPECT_EQ(bytes[6], static_cast<std::uint8_t>(msg::Type::kSwap));
  EXPECT_EQ(bytes[7], 0);
  EXPECT_EQ(body_length_of(bytes), 24u);
  EXPECT_EQ(bytes[12], 1);  // frame, least significant byte first
  EXPECT_EQ(bytes[20], 2);
}

TEST(ProtocolTest, NanRecordMetricSurvivesRoundTrip) {
  auto rec = sample_record(1, 0);
  rec.ms_between_presents = std::numeric_limits<double>::quiet_NaN();
  const auto bytes = encode(msg::Ready{FrameNumber{1}, {rec}});
  auto back = decode_exact(bytes);
  ASSERT_TRUE(back.ok()) << back.error().message;
  const auto& ready = std::get<msg::Ready>(*back);
  ASSERT_EQ(ready.records.size(), 1u);
  EXPECT_TRUE(std::isnan(ready.records[0].ms_between_presents));
  EXPECT_EQ(ready.records[0].ms_render, 22.0);
}

TEST(ProtocolTest, RecordWireSizeMatchesTheConstant) {
  const auto empty = encoded_size(msg::Ready{FrameNumber{1}, {}});
  const auto one = encoded_size(msg::Ready{FrameNumber{1}, {sample_record(0, 0)}});
  EXPECT_EQ(one - empty, kNodeFrameRecordWireBytes);
}

TEST(ProtocolTest, FullestReadyFitsTheMessageLimit) {
  msg::Ready ready{FrameNumber{5}, std::vector<NodeFrameRecord>(kMaxRecordsPerReady, sample_record(2, 4))};
  const auto bytes = encode(ready);
  EXPECT_LE(bytes.size(), kMaxMessageBytes);
  EXPECT_GT(bytes.size() + kNodeFrameRecordWireBytes, kMaxMessageBytes);
  auto back = decode_exact(bytes);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(std::get<msg::Ready>(*back).records.size(), kMaxRecordsPerReady);
}

TEST(ProtocolDeathTest, EncodingAnOversizedReadyIsABug) {
  msg::Ready ready{FrameNumber{5},
                   std::vector<NodeFrameRecord>(kMaxRecordsPerReady + 1, sample_record(2, 4))};
  EXPECT_DEATH((void)encode(ready), "kMaxRecordsPerReady");
}

TEST(ProtocolTest, EveryPrefixNeedsMoreBytesAndIsRejectedAsAWholeMessage) {
  for (const auto& m : sample_messages()) {
    SCOPED_TRACE(type_name(type_of(m)));
    const auto bytes = encode(m);
    for (std::size_t k = 0; k < bytes.size(); ++k) {
      std::span<const std::uint8_t> prefix(bytes.data(), k);
      auto d = decode(prefix);
      ASSERT_TRUE(d.ok()) << "prefix " << k << ": " << d.error().message;
      EXPECT_TRUE(d->need_more());
      EXPECT_EQ(d->consumed, 0u);
      EXPECT_GT(d->bytes_needed, k);
      EXPECT_LE(d->bytes_needed, bytes.size());
      auto whole = decode_exact(prefix);
      ASSERT_FALSE(whole.ok());
      EXPECT_EQ(whole.error().code, ErrorCode::kProtocol);
    }
  }
}

TEST(ProtocolTest, EveryBodyTruncatedUnderAConsistentLengthIsRejected) {
  for (const auto& m : sample_messages()) {
    SCOPED_TRACE(type_name(type_of(m)));
    const auto bytes = encode(m);
    const std::size_t body = bytes.size() - kHeaderBytes;
    for (std::size_t k = 0; k < body; ++k) {
      std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(kHeaderBytes + k));
      set_body_length(cut, static_cast<std::uint32_t>(k));
      auto d = decode(cut);
      ASSERT_FALSE(d.ok()) << "body cut to " << k << " of " << body;
      EXPECT_EQ(d.error().code, ErrorCode::kProtocol);
    }
  }
}

TEST(ProtocolTest, EveryWrongBodyLengthIsRejectedOrWaitsForMoreBytes) {
  for (const auto& m : sample_messages()) {
    SCOPED_TRACE(type_name(type_of(m)));
    const auto bytes = encode(m);
    const std::uint32_t body = body_length_of(bytes);
    for (std::uint32_t len = 0; len <= body + 16; ++len) {
      if (len == body) continue;
      // The buffer holds exactly what the forged length promises (zero padding),
      // so no "need more" escape: the body itself must be found inconsistent.
      std::vector<std::uint8_t> forged(bytes.begin(), bytes.begin() + kHeaderBytes);
      set_body_length(forged, len);
      for (std::uint32_t i = 0; i < len; ++i) forged.push_back(i < body ? bytes[kHeaderBytes + i] : 0);
      auto d = decode(forged);
      ASSERT_FALSE(d.ok()) << "length " << len << " instead of " << body;
    }
  }
}

TEST(ProtocolTest, OversizedLengthIsRejectedFromTheHeaderAlone) {
  for (std::uint32_t len : {static_cast<std::uint32_t>(kMaxBodyBytes + 1), 0x7FFFFFFFu, 0xFFFFFFFFu}) {
    const auto h = header(kProtocolMagic, kProtocolVersion, 7, len);
    auto d = decode(h);  // only 12 bytes: an oversized body is refused, not waited for
    ASSERT_FALSE(d.ok());
    EXPECT_NE(d.error().message.find("exceeds"), std::string::npos) << d.error().message;
  }
  auto at_limit = decode(header(kProtocolMagic, kProtocolVersion, 7, kMaxBodyBytes));
  ASSERT_TRUE(at_limit.ok());
  EXPECT_EQ(at_limit->bytes_needed, kMaxMessageBytes);
}

TEST(ProtocolTest, CorruptedMagicIsRejectedAsSoonAsItShows) {
  const auto bytes = encode(msg::TimeRequest{5});
  for (std::size_t i = 0; i < 4; ++i) {
    for (int flip : {0x01, 0x80, 0xFF}) {
      auto bad = bytes;
      bad[i] = static_cast<std::uint8_t>(bad[i] ^ flip);
      EXPECT_FALSE(decode(bad).ok());
      EXPECT_FALSE(decode(std::span<const std::uint8_t>(bad.data(), i + 1)).ok()) << "prefix " << i + 1;
    }
  }
  const std::string garbage = "GET / HTTP/1.1\r\n";
  auto d = decode(std::span(reinterpret_cast<const std::uint8_t*>(garbage.data()), garbage.size()));
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().message.find("magic"), std::string::npos);
}

TEST(ProtocolTest, OtherProtocolVersionsAreRejectedByName) {
  for (int v : {0, 1, 2, 3, 5, 0x0100, 0xFFFF}) {
    auto bytes = encode(msg::Quit{"bye"});
    bytes[4] = static_cast<std::uint8_t>(v);
    bytes[5] = static_cast<std::uint8_t>(v >> 8);
    auto d = decode(bytes);
    ASSERT_FALSE(d.ok()) << v;
    EXPECT_NE(d.error().message.find("protocol version " + std::to_string(v)), std::string::npos)
        << d.error().message;
    auto h = decode_header(bytes);
    EXPECT_FALSE(h.ok());
    EXPECT_EQ(foreign_version(bytes), static_cast<std::uint16_t>(v));
  }
  EXPECT_FALSE(foreign_version(encode(msg::Quit{"bye"})).has_value());
  EXPECT_FALSE(foreign_version(std::vector<std::uint8_t>{'X', 'S', 'Y', 'N', 4, 0}).has_value());
}

// A master of another version can always say why it refuses: a Refuse's
// layout is the same in every version.
TEST(ProtocolTest, ARefuseOfAnyVersionIsRead) {
  for (int v : {1, 2, 4, 0xFFFF}) {
    auto bytes = encode(msg::Refuse{"protocol version 3 is not supported (master speaks 4)"});
    bytes[4] = static_cast<std::uint8_t>(v);
    bytes[5] = static_cast<std::uint8_t>(v >> 8);
    auto d = decode_exact(bytes);
    ASSERT_TRUE(d.ok()) << v << ": " << d.error().message;
    ASSERT_TRUE(std::holds_alternative<msg::Refuse>(*d));
    EXPECT_EQ(std::get<msg::Refuse>(*d).reason,
              "protocol version 3 is not supported (master speaks 4)");
  }
}

TEST(ProtocolTest, UnknownTypesAreRejected) {
  for (int t : {0, 13, 14, 0x0107, 0xFFFF}) {
    auto bytes = encode(msg::TimeRequest{1});
    bytes[6] = static_cast<std::uint8_t>(t);
    bytes[7] = static_cast<std::uint8_t>(t >> 8);
    auto d = decode(bytes);
    ASSERT_FALSE(d.ok()) << t;
    EXPECT_NE(d.error().message.find("type"), std::string::npos);
  }
}

TEST(ProtocolTest, ABodyOfAnotherTypeIsRejected) {
  // A Swap body (three int64) relabelled as a fixed-size type of another size.
  // (TimeResponse has the same layout, so it would pass, as it should.)
  const auto swap = encode(msg::Swap{FrameNumber{1}, 2, 3});
  for (int t : {2, 3, 9, 11}) {
    auto bytes = swap;
    bytes[6] = static_cast<std::uint8_t>(t);
    EXPECT_FALSE(decode(bytes).ok()) << type_name(static_cast<msg::Type>(t));
  }
}

TEST(ProtocolTest, ForgedElementCountsAreRejectedWithoutReadingPastTheBody) {
  // Ready claiming 65535 records in a 10-byte body.
  auto ready = encode(msg::Ready{FrameNumber{3}, {}});
  ready[kHeaderBytes + 8] = 0xFF;
  ready[kHeaderBytes + 9] = 0xFF;
  auto d = decode(ready);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().message.find("Ready.records"), std::string::npos) << d.error().message;

  // Hello whose string length runs past the body.
  auto hello = encode(msg::Hello{1, "c", "n", {}});
  hello[kHeaderBytes + 2] = 0xFF;  // cluster length low byte
  auto h = decode(hello);
  ASSERT_FALSE(h.ok());
  EXPECT_NE(h.error().message.find("Hello.cluster"), std::string::npos) << h.error().message;
}

TEST(ProtocolTest, NonFiniteHeadOffsetIsRejected) {
  for (double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                     -std::numeric_limits<double>::infinity()}) {
    const auto bytes = encode(msg::FrameStart{FrameNumber{1}, 0, {0.0, bad, 0.0}});
    auto d = decode(bytes);
    ASSERT_FALSE(d.ok());
    EXPECT_NE(d.error().message.find("head_offset_m"), std::string::npos);
  }
}

TEST(ProtocolTest, AQuitFailedFlagOtherThanZeroOrOneIsRejected) {
  auto bytes = encode(msg::Quit{"replaced", true});
  const std::size_t flag_at = kHeaderBytes + 2 + std::string("replaced").size();
  ASSERT_EQ(bytes[flag_at], 1);
  bytes[flag_at] = 2;
  auto d = decode(bytes);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().message.find("Quit.failed"), std::string::npos) << d.error().message;
}

TEST(ProtocolTest, AFrameStartDrainFlagOtherThanZeroOrOneIsRejected) {
  auto bytes = encode(msg::FrameStart{FrameNumber{1}, 0, {}, true});
  ASSERT_EQ(bytes.back(), 1);
  bytes.back() = 2;
  auto d = decode(bytes);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().message.find("FrameStart.drain"), std::string::npos) << d.error().message;
}

TEST(ProtocolTest, InfiniteRecordMetricIsRejected) {
  auto rec = sample_record(0, 1);
  rec.ms_gpu = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(decode(encode(msg::Ready{FrameNumber{2}, {rec}})).ok());
}

TEST(ProtocolTest, MissedRetracesOutOfRangeAreRejected) {
  for (const std::int64_t bad :
       {std::int64_t{-1}, kMaxMissedRetraces + 1, std::numeric_limits<std::int64_t>::max()}) {
    auto rec = sample_record(0, 1);
    rec.missed_retraces = bad;
    const auto d = decode(encode(msg::Ready{FrameNumber{2}, {rec}}));
    ASSERT_FALSE(d.ok()) << bad;
    EXPECT_NE(d.error().message.find("record.missed_retraces"), std::string::npos);
  }
  auto rec = sample_record(0, 1);
  rec.missed_retraces = kMaxMissedRetraces;
  EXPECT_TRUE(decode(encode(msg::Ready{FrameNumber{2}, {rec}})).ok());
}

TEST(ProtocolTest, HugeRecordMetricsAreRejected) {
  auto rec = sample_record(0, 1);
  rec.ms_render = 1e308;  // finite, but a sum of two is not
  const auto d = decode(encode(msg::Ready{FrameNumber{2}, {rec}}));
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().message.find("record.ms_render"), std::string::npos);
  rec.ms_render = kMaxRecordMetric;
  rec.wake_error_us = -kMaxRecordMetric * 1.5;
  EXPECT_FALSE(decode(encode(msg::Ready{FrameNumber{2}, {rec}})).ok());
  rec.wake_error_us = -kMaxRecordMetric;
  EXPECT_TRUE(decode(encode(msg::Ready{FrameNumber{2}, {rec}})).ok());
}

// A GenlockReport time near INT64_MIN once sent the master's house-retrace
// search into a 2^63-step loop; wild times overflowed its offset arithmetic.
TEST(ProtocolTest, TimesIndicesAndFramesBeyondTheWireRangeAreRejectedByField) {
  using Set = std::function<Message(std::int64_t)>;
  const auto ready = [](auto set) {
    return [set](std::int64_t v) {
      NodeFrameRecord r = sample_record(0, 1);
      set(r, v);
      return Message{msg::Ready{FrameNumber{2}, {r}}};
    };
  };
  const std::vector<std::pair<const char*, Set>> fields = {
      {"GenlockReport.t_local_ns",
       [](std::int64_t v) {
         return Message{msg::GenlockReport{v, 0, 2, 0, 0}};
       }},
      {"GenlockReport.phase_error_ns",
       [](std::int64_t v) {
         return Message{msg::GenlockReport{0, v, 2, 0, 0}};
       }},
      {"GenlockReport.clock_offset_estimate_ns",
       [](std::int64_t v) {
         return Message{msg::GenlockReport{0, 0, 2, v, 0}};
       }},
      {"GenlockReport.clock_error_bound_ns",
       [](std::int64_t v) {
         return Message{msg::GenlockReport{0, 0, 2, 0, v}};
       }},
      {"TimeRequest.t1_ns", [](std::int64_t v) { return Message{msg::TimeRequest{v}}; }},
      {"TimeResponse.t2_ns",
       [](std::int64_t v) {
         return Message{msg::TimeResponse{0, v, 0}};
       }},
      {"Swap.target_retrace",
       [](std::int64_t v) {
         return Message{msg::Swap{FrameNumber{1}, v, 0}};
       }},
      {"Swap.frame",
       [](std::int64_t v) {
         return Message{msg::Swap{FrameNumber{v}, 0, 0}};
       }},
      {"Welcome.house_epoch_ns",
       [](std::int64_t v) {
         return Message{msg::Welcome{config::NodeId{0}, v, 1, FrameNumber{0}}};
       }},
      {"FrameStart.scene_time_ns",
       [](std::int64_t v) {
         return Message{msg::FrameStart{FrameNumber{1}, v, {}}};
       }},
      {"Ready.frame",
       [](std::int64_t v) {
         return Message{msg::Ready{FrameNumber{v}, {}}};
       }},
      {"record.t_present_true_ns",
       ready([](NodeFrameRecord& r, std::int64_t v) { r.t_present_true_ns = v; })},
      {"record.t_swap_received_true_ns",
       ready([](NodeFrameRecord& r, std::int64_t v) { r.t_swap_received_true_ns = v; })},
      {"record.retrace", ready([](NodeFrameRecord& r, std::int64_t v) { r.retrace = v; })},
      {"record.frame", ready([](NodeFrameRecord& r, std::int64_t v) { r.frame = FrameNumber{v}; })},
  };
  constexpr std::int64_t kLowest = std::numeric_limits<std::int64_t>::min();
  for (const auto& [field, make] : fields) {
    for (const std::int64_t bad :
         {kMaxWireValue + 1, -kMaxWireValue - 1, kMax + kMax / 2, kLowest}) {
      const auto d = decode(encode(make(bad)));
      ASSERT_FALSE(d.ok()) << field << " " << bad;
      EXPECT_NE(d.error().message.find(std::string(field) + " is out of range"), std::string::npos)
          << d.error().message;
    }
    for (const std::int64_t fine : {kMaxWireValue, -kMaxWireValue})
      EXPECT_TRUE(decode(encode(make(fine))).ok()) << field << " " << fine;
  }
}

TEST(ProtocolTest, AQuitWithMoreThan64RecordsIsRejected) {
  msg::Quit q{"stopped", false,
              std::vector<NodeFrameRecord>(kMaxRecordsPerQuit, sample_record(0, 1))};
  EXPECT_TRUE(decode(encode(q)).ok());
  auto bytes = encode(q);
  // One record more, written by hand (the encoder refuses it): count + body length.
  const auto extra = encode(msg::Ready{FrameNumber{0}, {sample_record(0, 1)}});
  bytes.insert(bytes.end(), extra.end() - static_cast<std::ptrdiff_t>(kNodeFrameRecordWireBytes),
               extra.end());
  const std::size_t count_at = kHeaderBytes + 2 + q.reason.size() + 1;
  bytes[count_at] = static_cast<std::uint8_t>(kMaxRecordsPerQuit + 1);
  set_body_length(bytes,
                  body_length_of(bytes) + static_cast<std::uint32_t>(kNodeFrameRecordWireBytes));
  const auto d = decode(bytes);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().message.find("Quit.records holds more than 64 records"), std::string::npos)
      << d.error().message;
}

TEST(ProtocolTest, UnknownGenlockStateIsRejected) {
  msg::GenlockReport report;
  report.state = 3;
  auto d = decode(encode(report));
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().message.find("GenlockReport.state"), std::string::npos);
}

TEST(ProtocolTest, NonPositiveHousePeriodIsRejected) {
  for (std::int64_t fs :
       {std::int64_t{0}, std::int64_t{-1}, kMin, std::numeric_limits<std::int64_t>::min()}) {
    EXPECT_FALSE(decode(encode(msg::Welcome{config::NodeId{0}, 0, fs, FrameNumber{0}})).ok());
  }
}

TEST(ProtocolTest, StreamOfMessagesDecodesOneAtATime) {
  std::vector<std::uint8_t> stream;
  const auto messages = sample_messages();
  for (const auto& m : messages) encode_to(m, stream);
  std::span<const std::uint8_t> rest(stream);
  std::size_t n = 0;
  while (!rest.empty()) {
    auto d = decode(rest);
    ASSERT_TRUE(d.ok()) << d.error().message;
    ASSERT_FALSE(d->need_more());
    EXPECT_EQ(*d->message, messages[n]);
    rest = rest.subspan(d->consumed);
    ++n;
  }
  EXPECT_EQ(n, messages.size());
}

TEST(ProtocolTest, TrailingBytesAfterOneMessageAreAnErrorOnlyForDecodeExact) {
  auto bytes = encode(msg::TimeRequest{9});
  bytes.push_back('W');
  EXPECT_FALSE(decode_exact(bytes).ok());
  auto d = decode(bytes);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->consumed, bytes.size() - 1);
}

TEST(ProtocolTest, TypeNamesAreReadable) {
  EXPECT_STREQ(type_name(msg::Type::kGenlockReport), "GenlockReport");
  EXPECT_STREQ(type_name(static_cast<msg::Type>(99)), "unknown");
}

}  // namespace
}  // namespace wallsync::sync
