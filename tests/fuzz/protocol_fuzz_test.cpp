// Runs the fuzz entry over a deterministic corpus: random bytes, random valid
// messages, and valid messages mutated (bit flips, overwrites, truncations,
// insertions, forged header fields, splices), so the decoder's contract is
// checked in every build, not only under libFuzzer.
#include "tests/fuzz/protocol_fuzz_entry.h"

#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "sync/protocol.h"

namespace wallsync::fuzz {
namespace {

using Bytes = std::vector<std::uint8_t>;

std::string random_string(std::mt19937_64& rng, std::size_t max_len) {
  std::string s(rng() % (max_len + 1), '\0');
  for (char& c : s) c = static_cast<char>(rng() & 0xFF);
  return s;
}

// A time, index or frame the wire carries: within ±kMaxWireValue.
std::int64_t random_i64(std::mt19937_64& rng) {
  return static_cast<std::int64_t>(rng() %
                                   (2 * static_cast<std::uint64_t>(sync::kMaxWireValue) + 1)) -
         sync::kMaxWireValue;
}

double random_double(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> d(-1e6, 1e6);
  return d(rng);
}

sync::NodeFrameRecord random_record(std::mt19937_64& rng) {
  sync::NodeFrameRecord r;
  r.node = config::NodeId{static_cast<std::uint32_t>(rng())};
  r.frame = sync::FrameNumber{random_i64(rng)};
  r.retrace = random_i64(rng);
  r.t_present_ns = random_i64(rng);
  r.t_present_true_ns = random_i64(rng);
  r.ms_render = random_double(rng);
  r.ms_gpu = random_double(rng);
  r.ms_barrier_wait = random_double(rng);
  r.ms_vsync_wait = random_double(rng);
  r.ms_between_presents = random_double(rng);
  r.ms_until_displayed = random_double(rng);
  r.missed_retraces = static_cast<std::int64_t>(rng() % (sync::kMaxMissedRetraces + 1));  // valid: 0..2^31
  r.wake_error_us = random_double(rng);
  r.t_swap_received_true_ns = random_i64(rng);
  return r;
}

sync::Message random_message(std::mt19937_64& rng) {
  namespace msg = sync::msg;
  switch (rng() % 12) {
    case 0: {
      msg::Hello h{static_cast<std::uint16_t>(rng()), random_string(rng, 40), random_string(rng, 40), {}};
      for (std::size_t i = rng() % 5; i > 0; --i) h.tiles.push_back(random_string(rng, 12));
      return h;
    }
    case 1: {
      msg::Challenge c;
      for (auto& b : c.nonce) b = static_cast<std::uint8_t>(rng());
      return c;
    }
    case 2: {
      msg::Auth a;
      for (auto& b : a.mac) b = static_cast<std::uint8_t>(rng());
      return a;
    }
    case 3:
      return msg::Welcome{config::NodeId{static_cast<std::uint32_t>(rng())}, random_i64(rng),
                          static_cast<std::int64_t>(rng() % sync::kMaxWireValue) + 1,
                          sync::FrameNumber{random_i64(rng)}};
    case 4: return msg::Refuse{random_string(rng, 80)};
    case 5:
      return msg::FrameStart{sync::FrameNumber{random_i64(rng)}, random_i64(rng),
                             {random_double(rng), random_double(rng), random_double(rng)},
                             rng() % 2 == 0};
    case 6: {
      msg::Ready r{sync::FrameNumber{random_i64(rng)}, {}};
      for (std::size_t i = rng() % 4; i > 0; --i) r.records.push_back(random_record(rng));
      return r;
    }
    case 7: return msg::Swap{sync::FrameNumber{random_i64(rng)}, random_i64(rng), random_i64(rng)};
    case 8: return msg::TimeRequest{random_i64(rng)};
    case 9: return msg::TimeResponse{random_i64(rng), random_i64(rng), random_i64(rng)};
    case 10:
      return msg::GenlockReport{random_i64(rng), random_i64(rng), static_cast<std::uint8_t>(rng() % 3),
                                random_i64(rng), random_i64(rng)};
    default: {
      msg::Quit q{random_string(rng, 20), rng() % 2 == 0};
      for (std::size_t i = rng() % 3; i > 0; --i) q.records.push_back(random_record(rng));
      return q;
    }
  }
}

Bytes mutate(Bytes b, std::mt19937_64& rng) {
  switch (rng() % 7) {
    case 0:  // flip one bit
      if (!b.empty()) b[rng() % b.size()] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
      break;
    case 1:  // overwrite a few bytes
      for (int i = 0; i < 4 && !b.empty(); ++i) b[rng() % b.size()] = static_cast<std::uint8_t>(rng());
      break;
    case 2:  // truncate
      b.resize(b.empty() ? 0 : rng() % b.size());
      break;
    case 3: {  // insert random bytes
      const auto at = b.empty() ? 0 : rng() % (b.size() + 1);
      Bytes extra(1 + rng() % 8);
      for (auto& x : extra) x = static_cast<std::uint8_t>(rng());
      b.insert(b.begin() + static_cast<std::ptrdiff_t>(at), extra.begin(), extra.end());
      break;
    }
    case 4:  // forge the body length
      if (b.size() >= sync::kHeaderBytes) {
        const std::uint32_t len = rng() % 3 == 0 ? static_cast<std::uint32_t>(rng())
                                                 : static_cast<std::uint32_t>(rng() % 200);
        for (int i = 0; i < 4; ++i) b[8 + i] = static_cast<std::uint8_t>(len >> (8 * i));
      }
      break;
    case 5:  // forge the type
      if (b.size() >= sync::kHeaderBytes) b[6] = static_cast<std::uint8_t>(rng() % 16);
      break;
    default:  // forge an element count or string length right after the fixed fields
      if (b.size() > sync::kHeaderBytes + 2) {
        const auto at = sync::kHeaderBytes + rng() % (b.size() - sync::kHeaderBytes - 1);
        b[at] = 0xFF;
        b[at + 1] = 0xFF;
      }
      break;
  }
  return b;
}

ProtocolOutcome run(const Bytes& b) { return check_protocol_input(b.data(), b.size()); }

TEST(ProtocolFuzzCorpusTest, RandomValidMessagesRoundTripThroughTheEntry) {
  std::mt19937_64 rng(1);
  for (int i = 0; i < 3000; ++i) {
    const auto m = random_message(rng);
    const auto outcome = run(sync::encode(m));
    ASSERT_EQ(outcome.messages, 1u) << sync::type_name(sync::type_of(m));
    ASSERT_FALSE(outcome.error);
    ASSERT_FALSE(outcome.need_more);
  }
}

TEST(ProtocolFuzzCorpusTest, RandomBytesAreRejectedWithoutACrash) {
  std::mt19937_64 rng(2);
  std::size_t errors = 0;
  for (int i = 0; i < 20000; ++i) {
    Bytes b(rng() % 256);
    for (auto& x : b) x = static_cast<std::uint8_t>(rng());
    if (run(b).error) ++errors;
  }
  EXPECT_GT(errors, 19000u);  // random bytes almost never start with "WSYN"
}

TEST(ProtocolFuzzCorpusTest, RandomBytesBehindAValidHeaderAreChecked) {
  std::mt19937_64 rng(3);
  std::size_t decoded = 0, errors = 0;
  for (int i = 0; i < 20000; ++i) {
    const auto type = static_cast<std::uint16_t>(1 + rng() % 12);
    const auto body = static_cast<std::uint32_t>(rng() % 120);
    Bytes b = {'W', 'S', 'Y', 'N', sync::kProtocolVersion, 0, static_cast<std::uint8_t>(type), 0,
               static_cast<std::uint8_t>(body), 0, 0, 0};
    for (std::uint32_t k = 0; k < body; ++k) b.push_back(static_cast<std::uint8_t>(rng()));
    const auto outcome = run(b);
    decoded += outcome.messages;
    errors += outcome.error ? 1 : 0;
  }
  // Both paths are exercised: fixed-size bodies of the right length with
  // values in range decode (27 with this seed), most random bodies do not.
  EXPECT_GT(decoded, 15u);
  EXPECT_GT(errors, 10000u);
}

TEST(ProtocolFuzzCorpusTest, MutatedMessagesAndStreamsKeepTheDecoderContract) {
  std::mt19937_64 rng(4);
  std::size_t errors = 0, need_more = 0, clean = 0;
  for (int i = 0; i < 30000; ++i) {
    Bytes b = sync::encode(random_message(rng));
    if (rng() % 4 == 0) sync::encode_to(random_message(rng), b);  // a stream of two
    for (int k = 1 + static_cast<int>(rng() % 3); k > 0; --k) b = mutate(std::move(b), rng);
    const auto outcome = run(b);
    if (outcome.error) ++errors;
    else if (outcome.need_more) ++need_more;
    else ++clean;
  }
  EXPECT_GT(errors, 1000u);
  EXPECT_GT(need_more, 1000u);
  EXPECT_GT(clean, 100u);
}

}  // namespace
}  // namespace wallsync::fuzz
