#include "sync/protocol.h"

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <type_traits>

#include "sync/genlock_state.h"

namespace wallsync::sync {
namespace {

[[noreturn]] void bug(const char* what) {
  std::fprintf(stderr, "wallsync: bug: protocol encode: %s\n", what);
  std::abort();
}

Error protocol_error(std::string message) {
  return make_error(ErrorCode::kProtocol, std::move(message));
}

// Little-endian writer; byte order is explicit so the code is endian-neutral.
class Writer {
 public:
  explicit Writer(std::vector<std::uint8_t>& out) : out_(out) {}
  template <typename T>
  void uint(T v) {
    static_assert(std::is_unsigned_v<T>);
    for (std::size_t i = 0; i < sizeof(T); ++i)
      out_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void i64(std::int64_t v) { uint(static_cast<std::uint64_t>(v)); }
  void f64(double v) { uint(std::bit_cast<std::uint64_t>(v)); }
  void str(const std::string& s) {
    if (s.size() > std::numeric_limits<std::uint16_t>::max()) bug("string longer than 65535 bytes");
    uint(static_cast<std::uint16_t>(s.size()));
    out_.insert(out_.end(), s.begin(), s.end());
  }
  void count(std::size_t n) {
    if (n > std::numeric_limits<std::uint16_t>::max()) bug("vector longer than 65535 elements");
    uint(static_cast<std::uint16_t>(n));
  }
  template <std::size_t N>
  void bytes(const std::array<std::uint8_t, N>& a) { out_.insert(out_.end(), a.begin(), a.end()); }

 private:
  std::vector<std::uint8_t>& out_;
};

// Bounds-checked little-endian reader: every read checks the remaining length
// first and a failed read leaves an error message instead of a value.
class Reader {
 public:
  explicit Reader(std::span<const std::uint8_t> in) : in_(in) {}

  template <typename T>
  bool uint(T& v, const char* field) {
    static_assert(std::is_unsigned_v<T>);
    if (!need(sizeof(T), field)) return false;
    T out = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) out = static_cast<T>(out | (T(in_[pos_ + i]) << (8 * i)));
    pos_ += sizeof(T);
    v = out;
    return true;
  }
  bool i64(std::int64_t& v, const char* field) {
    std::uint64_t u = 0;
    if (!uint(u, field)) return false;
    v = static_cast<std::int64_t>(u);
    return true;
  }
  // A time, retrace index or frame number: within ±kMaxWireValue.
  bool value(std::int64_t& v, const char* field) {
    if (!i64(v, field)) return false;
    if (v > kMaxWireValue || v < -kMaxWireValue) return fail(field, "is out of range");
    return true;
  }
  bool frame(FrameNumber& f, const char* field) { return value(f.value, field); }
  // finite: reject NaN and infinities; otherwise only infinities.
  bool f64(double& v, const char* field, bool allow_nan = false) {
    std::uint64_t u = 0;
    if (!uint(u, field)) return false;
    v = std::bit_cast<double>(u);
    if (std::isinf(v) || (!allow_nan && std::isnan(v))) return fail(field, "is not a finite number");
    return true;
  }
  bool str(std::string& s, const char* field) {
    std::uint16_t n = 0;
    if (!uint(n, field)) return false;
    if (!need(n, field)) return false;
    s.assign(reinterpret_cast<const char*>(in_.data() + pos_), n);
    pos_ += n;
    return true;
  }
  // Reads an element count and checks that n elements of at least min_bytes
  // each can still follow, so a forged count never drives an allocation.
  bool count(std::size_t& n, std::size_t min_bytes, const char* field) {
    std::uint16_t c = 0;
    if (!uint(c, field)) return false;
    if (static_cast<std::size_t>(c) * min_bytes > remaining())
      return fail(field, "count exceeds the message body");
    n = c;
    return true;
  }
  template <std::size_t N>
  bool bytes(std::array<std::uint8_t, N>& a, const char* field) {
    if (!need(N, field)) return false;
    std::memcpy(a.data(), in_.data() + pos_, N);
    pos_ += N;
    return true;
  }

  std::size_t remaining() const { return in_.size() - pos_; }
  const std::string& error() const { return error_; }
  bool fail(const char* field, const char* why) {
    if (error_.empty()) error_ = std::string(field) + ' ' + why;
    return false;
  }

 private:
  bool need(std::size_t n, const char* field) {
    if (n > remaining()) return fail(field, "runs past the end of the message body");
    return true;
  }
  std::span<const std::uint8_t> in_;
  std::size_t pos_ = 0;
  std::string error_;
};

// ---- bodies: one write_body/read_body pair per message --------------------

void write_record(Writer& w, const NodeFrameRecord& r) {
  w.uint(r.node.value);
  w.i64(r.frame.value);
  w.i64(r.retrace);
  w.i64(r.t_present_ns);
  w.i64(r.t_present_true_ns);
  w.f64(r.ms_render);
  w.f64(r.ms_gpu);
  w.f64(r.ms_barrier_wait);
  w.f64(r.ms_vsync_wait);
  w.f64(r.ms_between_presents);
  w.f64(r.ms_until_displayed);
  w.i64(r.missed_retraces);
  w.f64(r.wake_error_us);
  w.i64(r.t_swap_received_true_ns);
}

// Summed per node in the summary: a wild count must not overflow it.
bool missed_retraces_in_range(Reader& r, const NodeFrameRecord& x) {
  if (x.missed_retraces >= 0 && x.missed_retraces <= kMaxMissedRetraces) return true;
  return r.fail("record.missed_retraces", "is out of range");
}

// Record metrics are summed into means: a finite but huge value would make
// the sum infinite, which JSON cannot hold.
bool metrics_in_range(Reader& r, const NodeFrameRecord& x) {
  const std::pair<double, const char*> metrics[] = {
      {x.ms_render, "record.ms_render"},
      {x.ms_gpu, "record.ms_gpu"},
      {x.ms_barrier_wait, "record.ms_barrier_wait"},
      {x.ms_vsync_wait, "record.ms_vsync_wait"},
      {x.ms_between_presents, "record.ms_between_presents"},
      {x.ms_until_displayed, "record.ms_until_displayed"},
      {x.wake_error_us, "record.wake_error_us"},
  };
  for (const auto& [v, field] : metrics)
    if (std::abs(v) > kMaxRecordMetric) return r.fail(field, "is out of range");
  return true;
}

bool read_record(Reader& r, NodeFrameRecord& x) {
  constexpr bool kNan = true;  // record metrics may say "does not apply"
  return r.uint(x.node.value, "record.node") && r.frame(x.frame, "record.frame") &&
         r.value(x.retrace, "record.retrace") && r.value(x.t_present_ns, "record.t_present_ns") &&
         r.value(x.t_present_true_ns, "record.t_present_true_ns") &&
         r.f64(x.ms_render, "record.ms_render", kNan) && r.f64(x.ms_gpu, "record.ms_gpu", kNan) &&
         r.f64(x.ms_barrier_wait, "record.ms_barrier_wait", kNan) &&
         r.f64(x.ms_vsync_wait, "record.ms_vsync_wait", kNan) &&
         r.f64(x.ms_between_presents, "record.ms_between_presents", kNan) &&
         r.f64(x.ms_until_displayed, "record.ms_until_displayed", kNan) &&
         r.i64(x.missed_retraces, "record.missed_retraces") && missed_retraces_in_range(r, x) &&
         r.f64(x.wake_error_us, "record.wake_error_us", kNan) &&
         r.value(x.t_swap_received_true_ns, "record.t_swap_received_true_ns") &&
         metrics_in_range(r, x);
}

void write_body(Writer& w, const msg::Hello& m) {
  w.uint(m.protocol_version);
  w.str(m.cluster);
  w.str(m.node_name);
  w.count(m.tiles.size());
  for (const auto& t : m.tiles) w.str(t);
}
bool read_body(Reader& r, msg::Hello& m) {
  std::size_t n = 0;
  if (!(r.uint(m.protocol_version, "Hello.protocol_version") && r.str(m.cluster, "Hello.cluster") &&
        r.str(m.node_name, "Hello.node_name") && r.count(n, 2, "Hello.tiles")))
    return false;
  m.tiles.resize(n);
  for (auto& t : m.tiles)
    if (!r.str(t, "Hello.tiles[]")) return false;
  return true;
}

void write_body(Writer& w, const msg::Challenge& m) { w.bytes(m.nonce); }
bool read_body(Reader& r, msg::Challenge& m) { return r.bytes(m.nonce, "Challenge.nonce"); }

void write_body(Writer& w, const msg::Auth& m) { w.bytes(m.mac); }
bool read_body(Reader& r, msg::Auth& m) { return r.bytes(m.mac, "Auth.mac"); }

void write_body(Writer& w, const msg::Welcome& m) {
  w.uint(m.node_id.value);
  w.i64(m.house_epoch_ns);
  w.i64(m.house_period_fs);
  w.i64(m.join_frame.value);
}
bool read_body(Reader& r, msg::Welcome& m) {
  if (!(r.uint(m.node_id.value, "Welcome.node_id") &&
        r.value(m.house_epoch_ns, "Welcome.house_epoch_ns") &&
        r.value(m.house_period_fs, "Welcome.house_period_fs") &&
        r.frame(m.join_frame, "Welcome.join_frame")))
    return false;
  if (m.house_period_fs <= 0) return r.fail("Welcome.house_period_fs", "is not positive");
  return true;
}

void write_body(Writer& w, const msg::Refuse& m) { w.str(m.reason); }
bool read_body(Reader& r, msg::Refuse& m) { return r.str(m.reason, "Refuse.reason"); }

void write_body(Writer& w, const msg::FrameStart& m) {
  w.i64(m.frame.value);
  w.i64(m.scene_time_ns);
  for (double d : m.head_offset_m) w.f64(d);
  w.uint(static_cast<std::uint8_t>(m.drain ? 1 : 0));
}
bool read_body(Reader& r, msg::FrameStart& m) {
  std::uint8_t drain = 0;
  if (!(r.frame(m.frame, "FrameStart.frame") &&
        r.value(m.scene_time_ns, "FrameStart.scene_time_ns") &&
        r.f64(m.head_offset_m[0], "FrameStart.head_offset_m") &&
        r.f64(m.head_offset_m[1], "FrameStart.head_offset_m") &&
        r.f64(m.head_offset_m[2], "FrameStart.head_offset_m") && r.uint(drain, "FrameStart.drain")))
    return false;
  if (drain > 1) return r.fail("FrameStart.drain", "is not 0 or 1");
  m.drain = drain == 1;
  return true;
}

void write_body(Writer& w, const msg::Ready& m) {
  if (m.records.size() > kMaxRecordsPerReady) bug("Ready carries more than kMaxRecordsPerReady records");
  w.i64(m.frame.value);
  w.count(m.records.size());
  for (const auto& rec : m.records) write_record(w, rec);
}
bool read_body(Reader& r, msg::Ready& m) {
  std::size_t n = 0;
  if (!(r.frame(m.frame, "Ready.frame") && r.count(n, kNodeFrameRecordWireBytes, "Ready.records")))
    return false;
  m.records.resize(n);
  for (auto& rec : m.records)
    if (!read_record(r, rec)) return false;
  return true;
}

void write_body(Writer& w, const msg::Swap& m) {
  w.i64(m.frame.value);
  w.i64(m.target_retrace);
  w.i64(m.release_ns);
}
bool read_body(Reader& r, msg::Swap& m) {
  return r.frame(m.frame, "Swap.frame") && r.value(m.target_retrace, "Swap.target_retrace") &&
         r.value(m.release_ns, "Swap.release_ns");
}

void write_body(Writer& w, const msg::TimeRequest& m) { w.i64(m.t1_ns); }
bool read_body(Reader& r, msg::TimeRequest& m) {
  return r.value(m.t1_ns, "TimeRequest.t1_ns");
}

void write_body(Writer& w, const msg::TimeResponse& m) {
  w.i64(m.t1_ns);
  w.i64(m.t2_ns);
  w.i64(m.t3_ns);
}
bool read_body(Reader& r, msg::TimeResponse& m) {
  return r.value(m.t1_ns, "TimeResponse.t1_ns") && r.value(m.t2_ns, "TimeResponse.t2_ns") &&
         r.value(m.t3_ns, "TimeResponse.t3_ns");
}

void write_body(Writer& w, const msg::GenlockReport& m) {
  w.i64(m.t_local_ns);
  w.i64(m.phase_error_ns);
  w.uint(m.state);
  w.i64(m.clock_offset_estimate_ns);
  w.i64(m.clock_error_bound_ns);
}
bool read_body(Reader& r, msg::GenlockReport& m) {
  if (!(r.value(m.t_local_ns, "GenlockReport.t_local_ns") &&
        r.value(m.phase_error_ns, "GenlockReport.phase_error_ns") &&
        r.uint(m.state, "GenlockReport.state") &&
        r.value(m.clock_offset_estimate_ns, "GenlockReport.clock_offset_estimate_ns") &&
        r.value(m.clock_error_bound_ns, "GenlockReport.clock_error_bound_ns")))
    return false;
  if (!genlock_state_from_wire(m.state)) return r.fail("GenlockReport.state", "is not a genlock state");
  return true;
}

void write_body(Writer& w, const msg::Quit& m) {
  if (m.records.size() > kMaxRecordsPerQuit)
    bug("Quit carries more than kMaxRecordsPerQuit records");
  w.str(m.reason);
  w.uint(static_cast<std::uint8_t>(m.failed ? 1 : 0));
  w.count(m.records.size());
  for (const auto& rec : m.records) write_record(w, rec);
}
bool read_body(Reader& r, msg::Quit& m) {
  std::uint8_t failed = 0;
  if (!(r.str(m.reason, "Quit.reason") && r.uint(failed, "Quit.failed"))) return false;
  if (failed > 1) return r.fail("Quit.failed", "is not 0 or 1");
  m.failed = failed == 1;
  std::size_t n = 0;
  if (!r.count(n, kNodeFrameRecordWireBytes, "Quit.records")) return false;
  static_assert(kMaxRecordsPerQuit == 64, "the message below names the limit");
  if (n > kMaxRecordsPerQuit) return r.fail("Quit.records", "holds more than 64 records");
  m.records.resize(n);
  for (auto& rec : m.records)
    if (!read_record(r, rec)) return false;
  return true;
}

constexpr std::uint16_t kLastType = static_cast<std::uint16_t>(msg::Type::kQuit);
static_assert(std::variant_size_v<Message> == kLastType, "one Message alternative per Type");

template <std::size_t I>
Result<Message> read_alternative(std::uint16_t type, Reader& r) {
  if constexpr (I == std::variant_size_v<Message>) {
    return protocol_error("unknown message type " + std::to_string(type));
  } else {
    if (type != I + 1) return read_alternative<I + 1>(type, r);
    std::variant_alternative_t<I, Message> m;
    if (!read_body(r, m)) return protocol_error(std::string("malformed ") + type_name(msg::Type(type)) + ": " + r.error());
    return Message(std::move(m));
  }
}

std::uint32_t read_u32(std::span<const std::uint8_t> b, std::size_t at) {
  return std::uint32_t(b[at]) | std::uint32_t(b[at + 1]) << 8 | std::uint32_t(b[at + 2]) << 16 |
         std::uint32_t(b[at + 3]) << 24;
}
std::uint16_t read_u16(std::span<const std::uint8_t> b, std::size_t at) {
  return static_cast<std::uint16_t>(b[at] | b[at + 1] << 8);
}

}  // namespace

msg::Type type_of(const Message& m) { return static_cast<msg::Type>(m.index() + 1); }

const char* type_name(msg::Type t) {
  switch (t) {
    case msg::Type::kHello: return "Hello";
    case msg::Type::kChallenge: return "Challenge";
    case msg::Type::kAuth: return "Auth";
    case msg::Type::kWelcome: return "Welcome";
    case msg::Type::kRefuse: return "Refuse";
    case msg::Type::kFrameStart: return "FrameStart";
    case msg::Type::kReady: return "Ready";
    case msg::Type::kSwap: return "Swap";
    case msg::Type::kTimeRequest: return "TimeRequest";
    case msg::Type::kTimeResponse: return "TimeResponse";
    case msg::Type::kGenlockReport: return "GenlockReport";
    case msg::Type::kQuit: return "Quit";
  }
  return "unknown";
}

Result<Header> decode_header(std::span<const std::uint8_t> bytes) {
  if (bytes.size() < kHeaderBytes)
    return protocol_error("message header needs " + std::to_string(kHeaderBytes) + " bytes, got " +
                          std::to_string(bytes.size()));
  Header h{read_u32(bytes, 0), read_u16(bytes, 4), read_u16(bytes, 6), read_u32(bytes, 8)};
  if (h.magic != kProtocolMagic) return protocol_error("bad magic: not a wallsync message");
  if (h.version != kProtocolVersion && h.type != static_cast<std::uint16_t>(msg::Type::kRefuse))
    return protocol_error("unsupported protocol version " + std::to_string(h.version) +
                          " (this build speaks " + std::to_string(kProtocolVersion) + ")");
  if (h.type == 0 || h.type > kLastType)
    return protocol_error("unknown message type " + std::to_string(h.type));
  if (h.body_bytes > kMaxBodyBytes)
    return protocol_error("message body of " + std::to_string(h.body_bytes) +
                          " bytes exceeds the limit of " + std::to_string(kMaxBodyBytes));
  return h;
}

std::optional<std::uint16_t> foreign_version(std::span<const std::uint8_t> bytes) {
  if (bytes.size() < 6 || read_u32(bytes, 0) != kProtocolMagic) return std::nullopt;
  const std::uint16_t v = read_u16(bytes, 4);
  if (v == kProtocolVersion) return std::nullopt;
  return v;
}

std::size_t encoded_size(const Message& m) {
  // Encoding is cheap next to sending; one code path keeps size and bytes in step.
  std::vector<std::uint8_t> out;
  encode_to(m, out);
  return out.size();
}

void encode_to(const Message& m, std::vector<std::uint8_t>& out) {
  const std::size_t start = out.size();
  Writer w(out);
  w.uint(kProtocolMagic);
  w.uint(kProtocolVersion);
  w.uint(static_cast<std::uint16_t>(type_of(m)));
  w.uint(std::uint32_t{0});  // body length, patched below
  std::visit([&](const auto& body) { write_body(w, body); }, m);
  const std::size_t body = out.size() - start - kHeaderBytes;
  if (body > kMaxBodyBytes) bug("message exceeds kMaxMessageBytes");
  for (std::size_t i = 0; i < 4; ++i) out[start + 8 + i] = static_cast<std::uint8_t>(body >> (8 * i));
}

std::vector<std::uint8_t> encode(const Message& m) {
  std::vector<std::uint8_t> out;
  encode_to(m, out);
  return out;
}

Result<Decoded> decode(std::span<const std::uint8_t> bytes) {
  if (bytes.size() < kHeaderBytes) {
    // Reject a wrong start as early as it shows, so garbage closes a connection at once.
    static constexpr std::uint8_t kMagicBytes[4] = {'W', 'S', 'Y', 'N'};
    for (std::size_t i = 0; i < bytes.size() && i < 4; ++i)
      if (bytes[i] != kMagicBytes[i]) return protocol_error("bad magic: not a wallsync message");
    return Decoded{std::nullopt, 0, kHeaderBytes};
  }
  auto header = decode_header(bytes);
  if (!header) return header.error();
  const std::size_t total = kHeaderBytes + header->body_bytes;
  if (bytes.size() < total) return Decoded{std::nullopt, 0, total};
  Reader r(bytes.subspan(kHeaderBytes, header->body_bytes));
  auto m = read_alternative<0>(header->type, r);
  if (!m) return m.error();
  if (r.remaining() != 0)
    return protocol_error(std::string("malformed ") + type_name(msg::Type(header->type)) + ": " +
                          std::to_string(r.remaining()) + " unread bytes after the body");
  return Decoded{std::move(m).value(), total, 0};
}

Result<Message> decode_exact(std::span<const std::uint8_t> bytes) {
  auto d = decode(bytes);
  if (!d) return d.error();
  if (d->need_more())
    return protocol_error("truncated message: " + std::to_string(bytes.size()) + " of " +
                          std::to_string(d->bytes_needed) + " bytes");
  if (d->consumed != bytes.size())
    return protocol_error(std::to_string(bytes.size() - d->consumed) + " bytes after the message");
  return std::move(*d->message);
}

}  // namespace wallsync::sync
