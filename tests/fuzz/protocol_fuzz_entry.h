// The protocol decoder's fuzz entry: one function shared by the libFuzzer
// target (fuzz_protocol.cpp) and the deterministic corpus test, so the same
// checks run in every build and under the fuzzer.
//
// check_protocol_input decodes `data` as a stream of messages and checks the
// decoder's contract on whatever it gets: an error is a kProtocol value with a
// message; "need more" asks for more bytes than are there and no more than
// kMaxMessageBytes; a decoded message re-encodes to exactly the bytes it was
// decoded from (the encoding is canonical), and decode_exact agrees.
// A broken property aborts with a line on stderr (a finding for the fuzzer).
// Thread safety: pure; safe to call from several threads.
#pragma once

#include <cstddef>
#include <cstdint>

namespace wallsync::fuzz {

struct ProtocolOutcome {
  std::size_t messages = 0;  // decoded before the stream ended or failed
  bool error = false;        // the stream ended in a decode error
  bool need_more = false;    // the stream ended in an incomplete message
};

ProtocolOutcome check_protocol_input(const std::uint8_t* data, std::size_t size);

}  // namespace wallsync::fuzz
