// The in-process master::Server fixture shared by the server tests: a real
// loopback socket, a listener that records what reached it, raw clients.
#pragma once

#include <gtest/gtest.h>

#include <asio.hpp>

#include <atomic>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "cluster_harness.h"
#include "config/config_loader.h"
#include "master/server.h"

namespace wallsync::integration {

// Accepts every configured node; records what reached it.
class RecordingListener final : public master::ServerListener {
 public:
  explicit RecordingListener(const config::Config& c) : config_(c) {}
  master::Server* server = nullptr;

  Result<config::NodeId> check_hello(const sync::msg::Hello& hello) override {
    if (auto id = config_.find_node(hello.node_name)) return *id;
    return make_error(ErrorCode::kRefused, "unknown node '" + hello.node_name + "'");
  }
  void on_joined(config::NodeId node) override {
    std::lock_guard lock(mu_);
    joined_.push_back(node);
    history_.push_back("joined " + std::to_string(node.value));
    server->send(node, sync::msg::Welcome{node, 0, 16'666'666'666'667, sync::FrameNumber{1}});
  }
  void on_message(config::NodeId node, const sync::Message& m) override {
    {
      std::lock_guard lock(mu_);
      messages_.emplace_back(node, m);
    }
    if (on_message_hook) on_message_hook(node);
  }
  void on_disconnected(config::NodeId node, const std::string& reason) override {
    std::lock_guard lock(mu_);
    left_.emplace_back(node, reason);
    history_.push_back("left " + std::to_string(node.value) + ": " + reason);
    if (inside_send) reported_inside_send = true;
  }
  // Runs on the loop after each message is recorded; set it from the loop.
  std::function<void(config::NodeId from)> on_message_hook;
  // Set by a test around its Server::send calls (on the loop thread).
  std::atomic<bool> inside_send{false};
  std::atomic<bool> reported_inside_send{false};
  std::size_t message_count() {
    std::lock_guard lock(mu_);
    return messages_.size();
  }
  std::vector<std::pair<config::NodeId, sync::Message>> messages() {
    std::lock_guard lock(mu_);
    return messages_;
  }
  std::vector<std::pair<config::NodeId, std::string>> left() {
    std::lock_guard lock(mu_);
    return left_;
  }
  std::size_t joins() {
    std::lock_guard lock(mu_);
    return joined_.size();
  }
  // "joined N" and "left N: reason", in the order the listener heard them.
  std::vector<std::string> history() {
    std::lock_guard lock(mu_);
    return history_;
  }

 private:
  const config::Config& config_;
  std::mutex mu_;
  std::vector<config::NodeId> joined_;
  std::vector<std::pair<config::NodeId, sync::Message>> messages_;
  std::vector<std::pair<config::NodeId, std::string>> left_;
  std::vector<std::string> history_;
};

class ServerTest : public ::testing::Test {
 protected:
  // Runs f on the server's loop thread and waits for it.
  template <typename F>
  auto on_loop(F f) {
    std::packaged_task<decltype(f())()> task(std::move(f));
    auto result = task.get_future();
    asio::post(io_, [&task] { task(); });
    return result.get();
  }

  // The config the server runs with; a fixture may change it.
  virtual std::string config_text() {
    ClusterSpec spec;
    spec.nodes = default_nodes(3);
    spec.handshake_timeout_ms = 2000;
    return config_toml(spec);
  }

  void SetUp() override {
    auto loaded = config::parse_config(config_text(), "server_test.toml");
    ASSERT_TRUE(loaded) << loaded.error().to_string();
    config_ = std::move(loaded).value();
    listener_ = std::make_unique<RecordingListener>(*config_);
    master::ServerOptions options;
    options.any_port = true;
    options.log = [this](const std::string& line) {
      std::lock_guard lock(log_mu_);
      log_ += line + "\n";
    };
    server_ = std::make_unique<master::Server>(io_, *config_, *listener_, options);
    listener_->server = server_.get();
    ASSERT_TRUE(server_->start());
    work_.emplace(asio::make_work_guard(io_));
    thread_ = std::thread([this] { io_.run(); });
  }
  void TearDown() override {
    on_loop([this] { server_->stop(); });
    work_.reset();
    io_.stop();
    thread_.join();
  }

  sync::msg::Hello hello(int i) {
    sync::msg::Hello h;
    h.cluster = "itest";
    h.node_name = "n" + std::to_string(i);
    h.tiles = {"r0c" + std::to_string(i)};
    return h;
  }
  std::string log() {
    std::lock_guard lock(log_mu_);
    return log_;
  }

  std::optional<config::Config> config_;
  asio::io_context io_;
  std::optional<asio::executor_work_guard<asio::io_context::executor_type>> work_;
  std::unique_ptr<RecordingListener> listener_;
  std::unique_ptr<master::Server> server_;
  std::thread thread_;
  std::mutex log_mu_;
  std::string log_;
};

}  // namespace wallsync::integration
