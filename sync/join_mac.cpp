#include "sync/join_mac.h"

#include <sodium.h>

#include <cstdio>
#include <cstdlib>

namespace wallsync::sync {

namespace {

// sodium_init is idempotent and thread-safe; failing means no usable RNG at all.
void ensure_sodium() {
  if (sodium_init() < 0) {
    std::fprintf(stderr, "wallsync: bug: libsodium could not be initialised\n");
    std::abort();
  }
}

}  // namespace

JoinNonce make_join_nonce() {
  ensure_sodium();
  JoinNonce nonce{};
  randombytes_buf(nonce.data(), nonce.size());
  return nonce;
}

JoinMac compute_join_mac(std::string_view token, std::span<const std::uint8_t, kNonceBytes> nonce,
                         std::string_view node_name) {
  ensure_sodium();
  crypto_auth_hmacsha256_state state;
  crypto_auth_hmacsha256_init(&state, reinterpret_cast<const unsigned char*>(token.data()),
                              token.size());
  crypto_auth_hmacsha256_update(&state, nonce.data(), nonce.size());
  crypto_auth_hmacsha256_update(&state, reinterpret_cast<const unsigned char*>(node_name.data()),
                                node_name.size());
  JoinMac mac{};
  crypto_auth_hmacsha256_final(&state, mac.data());
  sodium_memzero(&state, sizeof state);
  return mac;
}

bool verify_join_mac(std::string_view token, std::span<const std::uint8_t, kNonceBytes> nonce,
                     std::string_view node_name, const JoinMac& mac) {
  // crypto_auth_hmacsha256_verify takes only 32-byte keys; the token may be any
  // length, so compute the HMAC and compare in constant time as verify does.
  const JoinMac expected = compute_join_mac(token, nonce, node_name);
  return crypto_verify_32(expected.data(), mac.data()) == 0;
}

}  // namespace wallsync::sync
