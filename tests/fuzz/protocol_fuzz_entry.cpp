#include "tests/fuzz/protocol_fuzz_entry.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <span>

#include "sync/protocol.h"

namespace wallsync::fuzz {
namespace {

[[noreturn]] void broken(const char* property) {
  std::fprintf(stderr, "protocol decoder property broken: %s\n", property);
  std::abort();
}

}  // namespace

ProtocolOutcome check_protocol_input(const std::uint8_t* data, std::size_t size) {
  ProtocolOutcome outcome;
  std::span<const std::uint8_t> rest(data, size);
  while (!rest.empty()) {
    auto d = sync::decode(rest);
    if (!d.ok()) {
      if (d.error().code != ErrorCode::kProtocol) broken("error code is not kProtocol");
      if (d.error().message.empty()) broken("error without a message");
      if (sync::decode_exact(rest).ok()) broken("decode_exact accepts what decode rejects");
      outcome.error = true;
      return outcome;
    }
    if (d->need_more()) {
      if (d->consumed != 0) broken("need more but bytes consumed");
      if (d->bytes_needed <= rest.size()) broken("need more asks for bytes that are there");
      if (d->bytes_needed > sync::kMaxMessageBytes) broken("need more asks past kMaxMessageBytes");
      if (sync::decode_exact(rest).ok()) broken("decode_exact accepts a truncated message");
      outcome.need_more = true;
      return outcome;
    }
    if (d->consumed < sync::kHeaderBytes || d->consumed > rest.size() ||
        d->consumed > sync::kMaxMessageBytes)
      broken("consumed byte count out of range");
    const auto whole = rest.first(d->consumed);
    auto again = sync::encode(*d->message);
    // A Refuse of another version is read too: it re-encodes in this one.
    if (sync::foreign_version(whole)) {
      if (!std::holds_alternative<sync::msg::Refuse>(*d->message))
        broken("a foreign version decodes");
      again[4] = whole[4];
      again[5] = whole[5];
    }
    if (again.size() != whole.size() || !std::equal(again.begin(), again.end(), whole.begin()))
      broken("decoded message does not re-encode to its bytes");
    auto exact = sync::decode_exact(whole);
    if (!exact.ok()) broken("decode_exact rejects a message decode accepts");
    if (sync::encode(*exact) != sync::encode(*d->message))
      broken("decode_exact decodes differently");
    ++outcome.messages;
    rest = rest.subspan(d->consumed);
  }
  return outcome;
}

}  // namespace wallsync::fuzz
