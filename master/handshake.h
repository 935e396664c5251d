// The master's side of the join handshake on one connection, sans-IO.
//
// The node sends Hello; the Hello is checked by the caller's HelloCheck
// (MasterCore::check_hello: version, cluster, node name known and not
// connected, tiles) and, if accepted, answered with Challenge{nonce}; the node
// answers Auth{mac}; a mac that verifies completes the join (the caller then
// sends MasterCore's Welcome), anything else is refused. Every refusal is a
// Refuse{reason} to send, and the same reason for the master's log.
// The MAC is sync/join_mac.h's, which the node computes with the same code.
// Thread safety: the free functions are reentrant; a ServerHandshake has one owner.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

#include "config/config.h"
#include "config/result.h"
#include "sync/join_mac.h"
#include "sync/protocol.h"

namespace wallsync::master {

using Nonce = sync::JoinNonce;
using Mac = sync::JoinMac;
using sync::compute_join_mac;
using sync::verify_join_mac;

class ServerHandshake {
 public:
  // Accepts a Hello (the node it names) or refuses it (kRefused, message = reason).
  using HelloCheck = std::function<Result<config::NodeId>(const sync::msg::Hello&)>;

  enum class Outcome {
    kContinue,  // send `reply` (the Challenge) and wait for the next message
    kJoined,    // the node is authenticated: send the Welcome
    kRefused,   // send `reply` (Refuse) and close
  };
  struct Step {
    Outcome outcome = Outcome::kContinue;
    std::optional<sync::Message> reply;
    config::NodeId node;   // kJoined, and kContinue after a Hello
    std::string node_name; // as the Hello gave it; empty before one
    std::string reason;    // kRefused
  };

  ServerHandshake(std::string token, HelloCheck check);

  // Requires: !finished().
  Step on_message(const sync::Message& message);
  bool finished() const { return state_ == State::kDone; }
  // The name a Hello claimed, once one arrived (for logs and duplicate checks).
  const std::string& claimed_name() const { return name_; }

 private:
  enum class State { kAwaitHello, kAwaitAuth, kDone };
  Step refuse(std::string reason);

  std::string token_;
  HelloCheck check_;
  State state_ = State::kAwaitHello;
  config::NodeId node_;
  std::string name_;
  Nonce nonce_{};
};

}  // namespace wallsync::master
