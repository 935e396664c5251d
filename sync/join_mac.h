// The join handshake's proof of the cluster token, shared by both ends.
//
// The MAC is HMAC-SHA-256 keyed by the cluster token's bytes (any length; an
// empty token is an empty key) over the 32-byte nonce of the master's
// Challenge followed by the node name's bytes (libsodium).
// Thread safety: reentrant.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include "sync/protocol.h"

namespace wallsync::sync {

using JoinNonce = std::array<std::uint8_t, kNonceBytes>;
using JoinMac = std::array<std::uint8_t, kMacBytes>;

// 32 fresh random bytes (libsodium randombytes_buf).
JoinNonce make_join_nonce();

// HMAC-SHA-256(key = token, message = nonce || node_name).
JoinMac compute_join_mac(std::string_view token, std::span<const std::uint8_t, kNonceBytes> nonce,
                         std::string_view node_name);

// Constant-time comparison of `mac` against the expected one.
bool verify_join_mac(std::string_view token, std::span<const std::uint8_t, kNonceBytes> nonce,
                     std::string_view node_name, const JoinMac& mac);

}  // namespace wallsync::sync
