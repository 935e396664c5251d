#include "master/handshake.h"

#include <utility>

namespace wallsync::master {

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
    nonce_ = sync::make_join_nonce();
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
