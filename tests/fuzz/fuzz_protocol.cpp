// libFuzzer target for the wire protocol decoder (built with clang only).
// Run: fuzz_protocol -runs=200000 -dict=tests/fuzz/protocol.dict [corpus-dir]
#include <cstddef>
#include <cstdint>

#include "tests/fuzz/protocol_fuzz_entry.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)wallsync::fuzz::check_protocol_input(data, size);
  return 0;
}
