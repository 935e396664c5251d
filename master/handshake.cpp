#include "master/handshake.h"

#include <sodium.h>

#include <cstdio>
#include <cstdlib>
#include <utility>

namespace wallsync::master {

namespace {

// sodium_init is idempotent and thread-safe; failing means no usable RNG at all.
void ensure_sodium() {
  if (sodium_init() < 0) {
    std::fprintf(stderr, "wallsync: bug: libsodium could not be initialised\n");
    std::abort();
  }
}

}  // namespace

Nonce make_nonce() {
  ensure_sodium();
  Nonce nonce{};
  randombytes_buf(nonce.data(), nonce.size());
  return nonce;
}

Mac compute_join_mac(std::string_view token, const Nonce& nonce, std::string_view node_name) {
  ensure_sodium();
  crypto_auth_hmacsha256_state state;
  crypto_auth_hmacsha256_init(&state, reinterpret_cast<const unsigned char*>(token.data()),
                              token.size());
  crypto_auth_hmacsha256_update(&state, nonce.data(), nonce.size());
  crypto_auth_hmacsha256_update(&state, reinterpret_cast<const unsigned char*>(node_name.data()),
                                node_name.size());
  Mac mac{};
  crypto_auth_hmacsha256_final(&state, mac.data());
  sodium_memzero(&state, sizeof state);
  return mac;
}

bool verify_join_mac(std::string_view token, const Nonce& nonce, std::string_view node_name,
                     const Mac& mac) {
  // crypto_auth_hmacsha256_verify takes only 32-byte keys; the token may be any
  // length, so compute the HMAC and compare in constant time as verify does.
  const Mac expected = compute_join_mac(token, nonce, node_name);
  return crypto_verify_32(expected.data(), mac.data()) == 0;
}

ServerHandshake::ServerHandshake(std::string token, HelloCheck check)
    : token_(std::move(token)), check_(std::move(check)) {}

ServerHandshake::Step ServerHandshake::refuse(std::string reason) {
  state_ = State::kDone;
  Step step;
  step.outcome = Outcome::kRefused;
  step.reply = sync::msg::Refuse{reason};
  step.node = node_;
  step.node_name = name_;
  step.reason = std::move(reason);
  return step;
}

ServerHandshake::Step ServerHandshake::on_message(const sync::Message& message) {
  if (state_ == State::kAwaitHello) {
    const auto* hello = std::get_if<sync::msg::Hello>(&message);
    if (!hello) {
      return refuse(std::string("expected Hello, got ") + sync::type_name(sync::type_of(message)));
    }
    name_ = hello->node_name;
    Result<config::NodeId> node = check_(*hello);
    if (!node) return refuse(node.error().message);
    node_ = *node;
    nonce_ = make_nonce();
    state_ = State::kAwaitAuth;
    Step step;
    step.node = node_;
    step.node_name = name_;
    step.reply = sync::msg::Challenge{nonce_};
    return step;
  }
  if (state_ == State::kAwaitAuth) {
    const auto* auth = std::get_if<sync::msg::Auth>(&message);
    if (!auth) {
      return refuse(std::string("expected Auth, got ") + sync::type_name(sync::type_of(message)));
    }
    if (!verify_join_mac(token_, nonce_, name_, auth->mac)) {
      return refuse("authentication failed for node '" + name_ + "' (wrong cluster token)");
    }
    state_ = State::kDone;
    Step step;
    step.outcome = Outcome::kJoined;
    step.node = node_;
    step.node_name = name_;
    return step;
  }
  std::fprintf(stderr, "wallsync: bug: ServerHandshake::on_message after the handshake\n");
  std::abort();
}

}  // namespace wallsync::master
