// The wire protocol between master and render nodes: message values and codec.
//
// Every message is a 12-byte header followed by its body, all little-endian:
//   magic u32 "WSYN" (bytes 'W' 'S' 'Y' 'N'), version u16, type u16, body length u32.
// Body fields are fixed-width integers, IEEE-754 doubles as their u64 bits,
// strings as u16 length + bytes, vectors as u16 count + elements.
// `decode` never trusts a length: the header is checked (magic, version (any
// for a Refuse), type,
// body length <= kMaxMessageBytes - kHeaderBytes) before any body byte is read
// or anything is allocated, every field is bounds-checked, and the body must be
// consumed exactly. Malformed input is an Error with code kProtocol, never a
// crash. Doubles must be finite, except a NodeFrameRecord metric, which may
// be NaN ("does not apply", frame_record.h). A prefix of a valid message is not an error
// for `decode` (a stream may deliver it in pieces): it reports "need more".
// The HMAC of Challenge/Auth is computed outside sync/; these are only bytes.
// Thread safety: pure functions over values.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "config/config.h"
#include "config/result.h"
#include "sync/frame_record.h"
#include "sync/time.h"

namespace wallsync::sync {

inline constexpr std::uint32_t kProtocolMagic = 0x4E595357u;  // "WSYN" read as LE u32
// 2: FrameStart.drain; 3: Quit.failed; 4: Quit.records
inline constexpr std::uint16_t kProtocolVersion = 4;
inline constexpr std::size_t kHeaderBytes = 12;
inline constexpr std::size_t kMaxMessageBytes = 64 * 1024;  // header + body
inline constexpr std::size_t kMaxBodyBytes = kMaxMessageBytes - kHeaderBytes;
inline constexpr std::size_t kNonceBytes = 32;
inline constexpr std::size_t kMacBytes = 32;
// Encoded size of one NodeFrameRecord inside Ready, and how many fit in one message.
inline constexpr std::size_t kNodeFrameRecordWireBytes = 108;
// A record's missed_retraces is 0..2^31 (a year at 60 Hz is 2^31 / 1.13).
inline constexpr std::int64_t kMaxMissedRetraces = std::int64_t{1} << 31;
// Its ms and µs metrics are NaN or at most 1e15 in magnitude (31 years in µs).
inline constexpr double kMaxRecordMetric = 1e15;
// Every time (ns), retrace index and frame number on the wire is within ±2^61
// (73 years of ns): a sum of three of them (a time, an offset, a clock's
// mapping) fits int64, so a wild peer cannot overflow the master's arithmetic.
inline constexpr std::int64_t kMaxWireValue = std::int64_t{1} << 61;
inline constexpr std::size_t kMaxRecordsPerReady = (kMaxBodyBytes - 8 - 2) / kNodeFrameRecordWireBytes;
// A Quit's records (the last ones), leaving room for its reason.
inline constexpr std::size_t kMaxRecordsPerQuit = 64;

namespace msg {

// Values of the header's type field. 0 and anything past kQuit are invalid.
enum class Type : std::uint16_t {
  kHello = 1,
  kChallenge = 2,
  kAuth = 3,
  kWelcome = 4,
  kRefuse = 5,
  kFrameStart = 6,
  kReady = 7,
  kSwap = 8,
  kTimeRequest = 9,
  kTimeResponse = 10,
  kGenlockReport = 11,
  kQuit = 12,
};

// node -> master: first message of a connection.
struct Hello {
  std::uint16_t protocol_version = kProtocolVersion;
  std::string cluster;
  std::string node_name;
  std::vector<std::string> tiles;  // tile names the node drives
  friend bool operator==(const Hello&, const Hello&) = default;
};
// master -> node: answer with Auth{HMAC(token, nonce)}.
struct Challenge {
  std::array<std::uint8_t, kNonceBytes> nonce{};
  friend bool operator==(const Challenge&, const Challenge&) = default;
};
struct Auth {
  std::array<std::uint8_t, kMacBytes> mac{};
  friend bool operator==(const Auth&, const Auth&) = default;
};
// master -> node: joined. House sync retrace k is at house_epoch_ns + k * period (master time).
struct Welcome {
  config::NodeId node_id;
  std::int64_t house_epoch_ns = 0;   // master time of house retrace 0
  std::int64_t house_period_fs = 0;  // house sync period in femtoseconds
  FrameNumber join_frame;            // earliest frame the node can take part in
  friend bool operator==(const Welcome&, const Welcome&) = default;
};
// master -> node: join refused; the node prints reason and exits.
struct Refuse {
  std::string reason;
  friend bool operator==(const Refuse&, const Refuse&) = default;
};
struct FrameStart {
  FrameNumber frame;
  std::int64_t scene_time_ns = 0;
  std::array<double, 3> head_offset_m{};  // viewer head offset from the configured eye
  // The run ends: answer at once with Ready (the last records); render and
  // present nothing, for this frame would have no record.
  bool drain = false;
  friend bool operator==(const FrameStart&, const FrameStart&) = default;
};
// node -> master: frame rendered; carries the records of f-1 and any not yet sent.
// Requires (encode): records.size() <= kMaxRecordsPerReady (a Quit's <= kMaxRecordsPerQuit).
struct Ready {
  FrameNumber frame;
  std::vector<NodeFrameRecord> records;
  friend bool operator==(const Ready&, const Ready&) = default;
};
// master -> node: present `frame` on house retrace `target_retrace`.
struct Swap {
  FrameNumber frame;
  std::int64_t target_retrace = 0;  // house-sync retrace index
  std::int64_t release_ns = 0;      // master time the barrier released
  friend bool operator==(const Swap&, const Swap&) = default;
};
// NTP four timestamps: t1 node send (local), t2 master receive, t3 master send (master).
struct TimeRequest {
  std::int64_t t1_ns = 0;
  friend bool operator==(const TimeRequest&, const TimeRequest&) = default;
};
struct TimeResponse {
  std::int64_t t1_ns = 0;
  std::int64_t t2_ns = 0;
  std::int64_t t3_ns = 0;
  friend bool operator==(const TimeResponse&, const TimeResponse&) = default;
};
// node -> master, about once a second, for timing.csv.
struct GenlockReport {
  std::int64_t t_local_ns = 0;
  std::int64_t phase_error_ns = 0;
  std::uint8_t state = 0;  // a GenlockState as its integer value; decode rejects others
  std::int64_t clock_offset_estimate_ns = 0;  // master minus local, as estimated
  std::int64_t clock_error_bound_ns = 0;
  friend bool operator==(const GenlockReport&, const GenlockReport&) = default;
};
// either way: orderly end of the connection.
struct Quit {
  std::string reason;
  // master -> node: the node's run failed (its connection was replaced as
  // stale): it exits with status 1, not 0.
  bool failed = false;
  // node -> master: the records not yet sent, at most kMaxRecordsPerQuit (a
  // node stopped by a signal leaves with the record of its last present).
  std::vector<NodeFrameRecord> records = {};
  friend bool operator==(const Quit&, const Quit&) = default;
};

}  // namespace msg

// Alternatives are in Type order: index() + 1 == the wire type value.
using Message = std::variant<msg::Hello, msg::Challenge, msg::Auth, msg::Welcome, msg::Refuse,
                             msg::FrameStart, msg::Ready, msg::Swap, msg::TimeRequest,
                             msg::TimeResponse, msg::GenlockReport, msg::Quit>;

msg::Type type_of(const Message& m);
const char* type_name(msg::Type t);  // "Hello", ...; "unknown" for invalid values

struct Header {
  std::uint32_t magic = 0;
  std::uint16_t version = 0;
  std::uint16_t type = 0;
  std::uint32_t body_bytes = 0;
};

// Checks a header (needs kHeaderBytes): magic, version, type in range, body length bounded.
// A Refuse of any version is taken: its layout (one string) is the same in
// every version, so a peer of another version can always be told why.
Result<Header> decode_header(std::span<const std::uint8_t> bytes);

// The version of a wallsync header (magic right) whose version is not this
// build's; empty otherwise, or with fewer than 6 bytes.
std::optional<std::uint16_t> foreign_version(std::span<const std::uint8_t> bytes);

// Bytes `encode` will produce for m (header included).
std::size_t encoded_size(const Message& m);

// Requires: encoded_size(m) <= kMaxMessageBytes (strings <= 65535 bytes, vectors
// <= 65535 elements, Ready within kMaxRecordsPerReady); a violation is a bug and aborts.
std::vector<std::uint8_t> encode(const Message& m);
// Appends to `out` instead of returning a new buffer.
void encode_to(const Message& m, std::vector<std::uint8_t>& out);

struct Decoded {
  std::optional<Message> message;  // empty: need more bytes
  std::size_t consumed = 0;        // bytes of the input that message took; 0 when need more
  std::size_t bytes_needed = 0;    // when need more: total bytes needed before trying again
  bool need_more() const { return !message.has_value(); }
};

// Decodes the first message of a stream. Extra bytes after it are left for the
// next call. An incomplete (but so far valid) prefix gives need_more().
Result<Decoded> decode(std::span<const std::uint8_t> bytes);

// Decodes exactly one whole message: a truncated input or trailing bytes are errors.
Result<Message> decode_exact(std::span<const std::uint8_t> bytes);

}  // namespace wallsync::sync
