#include "node/node_process.h"

#include <cstdio>
#include <map>
#include <optional>
#include <thread>

#include <gtest/gtest.h>

#include "config/config_loader.h"
#include "node/system_clock.h"
#include "scripted_master.h"
#include "sync/house_sync.h"
#include "sync/sim_clock.h"

namespace wallsync::node {
namespace {

using std::chrono::milliseconds;
using testing::ScriptedMaster;

const std::string kToken = "0123456789abcdef0123456789abcdef";

config::Config one_node(bool swaplock = true) {
  const std::string text = R"(
[cluster]
name = "bench"
token = ")" + kToken + R"("
[display]
refresh_hz = 60.0
resolution = [64, 36]
[wall]
rows = 1
columns = 1
[sync]
genlock = false
swaplock = )" + (swaplock ? "true" : "false") +
                           R"(
clock_sync_interval_ms = 20
[[node]]
name = "solo"
tiles = ["r0c0"]
clock_offset_ms = 7.0
clock_drift_ppm = 40.0
render_ms = 2.0
)";
  Result<config::Config> c = config::parse_config(text, "test.toml");
  if (!c) {
    ADD_FAILURE() << c.error().to_string();
    std::abort();
  }
  return std::move(c).value();
}

// Captures the node's log lines.
struct LogFile {
  std::FILE* f = std::tmpfile();
  ~LogFile() { std::fclose(f); }
  std::string text() const {
    std::fflush(f);
    std::rewind(f);
    std::string out;
    char buf[512];
    while (std::fgets(buf, sizeof buf, f)) out += buf;
    return out;
  }
};

NodeRunOptions options_for(std::uint16_t port, std::FILE* log) {
  NodeRunOptions o;
  o.port = port;
  o.connect_deadline = std::chrono::seconds(10);
  o.log = log;
  o.handle_signals = false;
  return o;
}

sync::msg::Welcome welcome_now(const sync::HouseSync& house) {
  sync::msg::Welcome w;
  w.node_id = config::NodeId{0};
  w.house_epoch_ns = house.epoch_ns;
  w.house_period_fs = house.period_fs;
  w.join_frame = sync::FrameNumber{1};
  return w;
}

TEST(NodeProcess, PresentsEachFrameOnItsTargetRetraceAndShipsTheRecords) {
  const config::Config c = one_node();
  ScriptedMaster master;
  testing::FrameScript script;
  std::thread t([&] { script.run(master, kToken, 4); });
  LogFile log;
  NodeProcess node(c, config::NodeId{0}, options_for(master.port(), log.f));
  const int rc = node.run();
  t.join();
  ASSERT_TRUE(script.failure.empty()) << script.failure << "\n" << log.text();
  EXPECT_EQ(rc, 0) << log.text();
  EXPECT_TRUE(script.eof_after_quit);
  EXPECT_EQ(node.frames_presented(), 4);  // the drain frame is rendered, never presented
  ASSERT_EQ(script.records.size(), 4u);
  const double period_ms = 1000.0 / 60.0;
  for (const auto& [frame, r] : script.records) {
    SCOPED_TRACE("frame " + std::to_string(frame));
    EXPECT_EQ(r.node, config::NodeId{0});
    EXPECT_GE(r.wake_error_us, 0.0);     // precise wait never wakes early
    EXPECT_GE(r.ms_render, 2.0 - 1e-6);  // the null renderer's render_ms
    EXPECT_GE(r.ms_vsync_wait, 0.0);
    EXPECT_GE(r.ms_barrier_wait, 0.0);
    EXPECT_GE(r.missed_retraces, 0);
    // On the house retrace asked for, give or take one (the node's clock estimate).
    EXPECT_NEAR(static_cast<double>(r.retrace), static_cast<double>(script.targets.at(frame)),
                1.0 + static_cast<double>(r.missed_retraces));
    if (frame > 1) {
      EXPECT_GT(r.ms_between_presents, period_ms * 0.5);
    }
  }
  // True time is CLOCK_MONOTONIC; the node's own clock is 7 ms + 40 ppm over it (base_t0 = 0).
  const SystemClock mono;
  const sync::SimulatedPcClock known(mono, milliseconds(7), 40.0);
  for (const auto& [frame, r] : script.records) {
    EXPECT_EQ(sync::to_ns(known.to_local(sync::from_ns(r.t_present_true_ns))), r.t_present_ns);
  }
  const std::string text = log.text();
  EXPECT_NE(text.find("joined cluster 'bench'"), std::string::npos) << text;
  EXPECT_NE(text.find("the master ended the run: run complete"), std::string::npos) << text;
}

TEST(NodeProcess, MasterClosingTheConnectionEndsTheNodeWithStatusOne) {
  const config::Config c = one_node();
  ScriptedMaster master;
  std::thread t([&] {
    ASSERT_TRUE(master.accept());
    const sync::HouseSync house = sync::HouseSync::from_refresh(60.0, SystemClock::read());
    ASSERT_TRUE(master.join(kToken, welcome_now(house)).mac_ok);
    (void)master.read_until<sync::msg::TimeRequest>();
    master.close_connection();  // as when the master process dies
  });
  LogFile log;
  NodeProcess node(c, config::NodeId{0}, options_for(master.port(), log.f));
  const int rc = node.run();
  t.join();
  EXPECT_EQ(rc, 1);
  const std::string text = log.text();
  EXPECT_NE(
      text.find("master 127.0.0.1:" + std::to_string(master.port()) + " gone (connection closed)"),
      std::string::npos)
      << text;
}

TEST(NodeProcess, RefusedJoinPrintsTheReasonAndEndsWithStatusTwo) {
  const config::Config c = one_node();
  ScriptedMaster master;
  std::thread t([&] {
    ASSERT_TRUE(master.accept());
    ASSERT_TRUE(master.read_until<sync::msg::Hello>());
    master.write(sync::msg::Refuse{"tiles of node 'solo' do not match the config"});
    master.wait_eof();
  });
  LogFile log;
  NodeProcess node(c, config::NodeId{0}, options_for(master.port(), log.f));
  const int rc = node.run();
  t.join();
  EXPECT_EQ(rc, 2);
  EXPECT_NE(log.text().find("refused by the master: tiles of node 'solo' do not match the config"),
            std::string::npos)
      << log.text();
}

TEST(NodeProcess, UnreachableMasterEndsWithStatusOneAfterTheConnectDeadline) {
  const config::Config c = one_node();
  LogFile log;
  NodeRunOptions o = options_for(ScriptedMaster::free_port(), log.f);
  o.connect_deadline = milliseconds(200);
  NodeProcess node(c, config::NodeId{0}, o);
  EXPECT_EQ(node.run(), 1);
  EXPECT_NE(log.text().find("not reachable"), std::string::npos) << log.text();
}

TEST(NodeProcess, RendererThatCannotStartEndsTheNodeWithTheReason) {
  const config::Config c = one_node();
  ScriptedMaster master;  // listening, but the node stops before it matters
  LogFile log;
  NodeRunOptions o = options_for(master.port(), log.f);
  o.make_renderer = [](const std::atomic<bool>*) -> Result<std::unique_ptr<TileRenderer>> {
    return make_error(ErrorCode::kUnavailable, "no GL context");
  };
  NodeProcess node(c, config::NodeId{0}, o);
  EXPECT_EQ(node.run(), 1);
  EXPECT_NE(log.text().find("cannot start the renderer: no GL context"), std::string::npos)
      << log.text();
}

// When a renderer hands each frame over and when it is told the frame is on
// the display (CLOCK_MONOTONIC ns), per frame. Written on the frame thread,
// read after NodeProcess::run() returned.
class RecordingRenderer final : public TileRenderer {
 public:
  struct Times {
    std::int64_t swap_ns = 0;
    std::int64_t display_ns = 0;
  };
  explicit RecordingRenderer(std::map<std::int64_t, Times>* out) : out_(out) {}
  Result<RenderTiming> render(const FrameInput& in) override {
    back_ = in.frame;
    return RenderTiming{};
  }
  void swap() override {
    front_ = back_;
    (*out_)[front_].swap_ns = sync::to_ns(SystemClock::read());
  }
  void display() override { (*out_)[front_].display_ns = sync::to_ns(SystemClock::read()); }

 private:
  std::map<std::int64_t, Times>* out_;
  std::int64_t back_ = -1;
  std::int64_t front_ = -1;
};

TEST(NodeProcess, AFrameIsHandedOverBeforeItsRetraceAndDisplayedAtTheFlip) {
  const config::Config c = one_node();
  ScriptedMaster master;
  testing::FrameScript script;
  std::thread t([&] { script.run(master, kToken, 4); });
  LogFile log;
  std::map<std::int64_t, RecordingRenderer::Times> times;
  NodeRunOptions o = options_for(master.port(), log.f);
  o.make_renderer = [&times](const std::atomic<bool>*) -> Result<std::unique_ptr<TileRenderer>> {
    return std::unique_ptr<TileRenderer>(std::make_unique<RecordingRenderer>(&times));
  };
  NodeProcess node(c, config::NodeId{0}, o);
  EXPECT_EQ(node.run(), 0) << log.text();
  t.join();
  ASSERT_TRUE(script.failure.empty()) << script.failure << "\n" << log.text();
  ASSERT_EQ(script.records.size(), 4u);
  for (const auto& [frame, r] : script.records) {
    SCOPED_TRACE("frame " + std::to_string(frame));
    ASSERT_TRUE(times.count(frame));
    const auto& tm = times.at(frame);
    // The record's present is the flip (true time = CLOCK_MONOTONIC here).
    EXPECT_LE(tm.swap_ns, r.t_present_true_ns);
    EXPECT_GE(tm.display_ns, r.t_present_true_ns);
  }
}

}  // namespace
}  // namespace wallsync::node
