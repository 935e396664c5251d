#include "sync/sim/simulator.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <utility>

#include "sync/master_core.h"
#include "sync/node_core.h"
#include "sync/sim/event_queue.h"
#include "sync/sim/rng.h"
#include "sync/sim_clock.h"
#include "sync/swap_barrier.h"

namespace wallsync::sync::sim {
namespace {

Duration us(double v) { return Duration(static_cast<std::int64_t>(std::llround(v * 1e3))); }
Duration ms(double v) { return Duration(static_cast<std::int64_t>(std::llround(v * 1e6))); }

struct SimNode {
  SimNode(const Clock& base, const config::NodeConfig& c)
      : clock(base, ms(c.clock_offset_ms), c.clock_drift_ppm) {}
  SimulatedPcClock clock;
  std::optional<NodeCore> core;
  std::uint32_t gen = 0;           // process incarnation; stale events are dropped
  bool alive = false;
  std::int64_t stalled_until = 0;  // true ns
  std::int64_t up_last = 0;        // FIFO: last arrival on node → master
  std::int64_t down_last = 0;      // FIFO: last arrival on master → node
  std::optional<std::int64_t> wake_pending;  // true ns of the earliest scheduled wake
  std::optional<std::uint32_t> master_gen;   // the connection the master knows
  double render_cost_ms = 0.0;               // of the frame being rendered
  TimePoint submitted_local{};               // when the outstanding swap was handed over
};

// Tree relay state of one vertex for one frame.
struct RelayFrame {
  std::vector<std::uint32_t> batch;  // nodes whose Ready is held
  std::vector<std::uint32_t> slots;  // their message slots
  std::size_t seen = 0;
  bool forwarded = false;
};

}  // namespace

struct Simulator::Impl {
  Impl(const config::Config& cfg, SimOptions opts)
      : options(std::move(opts)),
        seed(options.seed ? *options.seed : cfg.simulation.seed),
        config(options.nodes ? scale_config(cfg, *options.nodes, seed) : cfg),
        rng(seed),
        tree(config.nodes.size(), std::max<std::size_t>(2, options.tree_fanout)) {
    nodes.reserve(config.nodes.size());
    for (const auto& n : config.nodes) nodes.push_back(std::make_unique<SimNode>(clock, n));
    MasterOptions mo;
    mo.run_start = TimePoint{};
    mo.frame_limit = options.frames;
    if (options.seconds) mo.run_duration = Duration(static_cast<std::int64_t>(std::llround(*options.seconds * 1e9)));
    mo.local_to_true = [this](config::NodeId n, TimePoint local) { return nodes[n.value]->clock.to_base(local); };
    master.emplace(config, std::move(mo));
    relays.resize(config.nodes.size());
  }

  SimOptions options;
  std::uint64_t seed;
  config::Config config;
  Rng rng;
  BarrierTree tree;
  FakeClock clock;  // virtual true time = master time
  std::vector<std::unique_ptr<SimNode>> nodes;
  std::optional<MasterCore> master;
  EventQueue queue;
  std::vector<std::map<std::int64_t, RelayFrame>> relays;
  std::int64_t tx_free = 0;  // master interface busy until
  std::int64_t rx_free = 0;
  std::deque<Ev> inbox;      // arrived at the master, not yet handled (arrival order)
  bool take_scheduled = false;
  std::optional<std::int64_t> master_wake;
  RecordSink* sink = nullptr;
  std::uint64_t processed = 0;
  bool done = false;

  std::int64_t now() const { return to_ns(clock.now()); }
  bool tree_mode() const { return options.topology == Topology::kTree; }

  void push(Ev e) { queue.push(e); }
  std::uint32_t store(Message m) { return queue.store(std::move(m)); }
  Message take(std::uint32_t slot) { return queue.take(slot); }

  std::int64_t link_delay() {
    const auto& s = config.simulation;
    Duration d = us(s.link_latency_us) + us(rng.uniform(0.0, s.link_jitter_us));
    if (rng.bernoulli(s.spike_probability)) d += ms(s.spike_ms);
    return to_ns(d);
  }

  void event(std::uint32_t node, std::string kind, std::string detail) {
    sink->on_event(Event{master->open_frame(), config::NodeId{node}, std::move(kind), std::move(detail)});
  }

  // --- node side -----------------------------------------------------------

  void node_send(std::uint32_t n, Message m) {
    SimNode& sn = *nodes[n];
    const std::int64_t t = now();
    if (tree_mode() && std::holds_alternative<msg::Ready>(m)) {
      // A node is its own first relay.
      tree_ready(static_cast<std::uint32_t>(n), {{n, store(std::move(m))}}, t);
      return;
    }
    sn.up_last = std::max(sn.up_last, t + link_delay());
    push({sn.up_last, 0, Kind::kToMaster, n, sn.gen, 0, store(std::move(m))});
  }

  void apply(std::uint32_t n, NodeOutput out) {
    SimNode& sn = *nodes[n];
    const std::int64_t t = now();
    for (auto& m : out.send) node_send(n, std::move(m));
    if (out.render) {
      const auto& c = config.nodes[n];
      const double cost_ms = std::max(0.0, c.render_ms + rng.uniform(-c.render_jitter_ms, c.render_jitter_ms));
      sn.render_cost_ms = cost_ms;
      const TimePoint done_local = sn.clock.to_local(clock.now()) + ms(cost_ms);
      push({std::max(t, to_ns(sn.clock.to_base(done_local))), 0, Kind::kNodeRendered, n, sn.gen,
            out.render->frame.value, 0});
    }
    if (out.present) {
      // The node wakes late by the jitter to hand the swap over, then waits for the flip.
      const Duration late(static_cast<std::int64_t>(
          rng.uniform(0.0, static_cast<double>(to_ns(options.wake_jitter)))));
      const TimePoint now_local = sn.clock.to_local(clock.now());
      sn.submitted_local = std::max(now_local, out.present->submit_local + late);
      TimePoint done_local = out.present->at_local;  // the flip
      if (sn.submitted_local > done_local && out.present->period > Duration::zero()) {
        const std::int64_t p = to_ns(out.present->period);
        done_local += Duration((to_ns(sn.submitted_local - done_local) + p - 1) / p * p);
      }
      push({std::max(t, to_ns(sn.clock.to_base(done_local))), 0, Kind::kNodePresent, n, sn.gen,
            out.present->frame.value, 0});
    }
    if (out.wake_at) {
      const std::int64_t w = std::max(t, to_ns(sn.clock.to_base(*out.wake_at)));
      if (!sn.wake_pending || w < *sn.wake_pending) {
        sn.wake_pending = w;
        push({w, 0, Kind::kNodeWake, n, sn.gen, 0, 0});
      }
    }
    if (out.quit) {
      sn.alive = false;
      sn.core.reset();
      ++sn.gen;
    }
  }

  void connect(std::uint32_t n) {
    SimNode& sn = *nodes[n];
    sn.alive = true;
    sn.wake_pending.reset();
    NodeOptions no;
    SimulatedPcClock* pc = &sn.clock;
    no.local_to_true = [pc](TimePoint local) { return pc->to_base(local); };
    sn.core.emplace(config, config::NodeId{n}, std::move(no));
    node_send(n, sn.core->hello());
  }

  void crash(std::uint32_t n) {
    SimNode& sn = *nodes[n];
    if (!sn.alive) return;
    sn.alive = false;
    sn.core.reset();
    ++sn.gen;
    // The master sees the connection drop after what was already on the wire.
    sn.up_last = std::max(sn.up_last, now() + link_delay());
    push({sn.up_last, 0, Kind::kDisconnect, n, sn.gen, 0, 0});
  }

  // --- master side ---------------------------------------------------------

  void master_send(const Outgoing& o, std::int64_t& tx) {
    SimNode& sn = *nodes[o.to.value];
    tx = std::max(tx, now()) + to_ns(options.master_message_cost);
    sn.down_last = std::max(sn.down_last, tx + link_delay());
    if (!sn.master_gen) return;
    push({sn.down_last, 0, Kind::kToNode, o.to.value, *sn.master_gen, 0, store(o.message)});
  }

  void apply(MasterOutput out) {
    const std::int64_t t = now();
    std::int64_t tx = std::max(tx_free, t);
    std::optional<std::int64_t> tree_swap_frame;
    for (const auto& o : out.send) {
      if (tree_mode()) {
        if (const auto* sw = std::get_if<msg::Swap>(&o.message)) {
          // One Swap to the root vertex; the tree carries it to everyone.
          if (tree_swap_frame == sw->frame.value) continue;
          tree_swap_frame = sw->frame.value;
          tx = std::max(tx, t) + to_ns(options.master_message_cost);
          push({tx + link_delay(), 0, Kind::kTreeSwap, 0, 0, 0, store(o.message)});
          continue;
        }
      }
      master_send(o, tx);
    }
    tx_free = tx;
    for (const auto n : out.disconnect) nodes[n.value]->master_gen.reset();
    for (const auto& r : out.frames) sink->on_frame(r);
    for (const auto& r : out.cluster) sink->on_cluster(r);
    for (const auto& r : out.timing) sink->on_timing(r);
    for (const auto& e : out.events) sink->on_event(e);
    for (const auto& [n, s] : out.status) sink->on_status(n, s);
    if (out.wake_at) {
      const std::int64_t w = std::max(t, to_ns(*out.wake_at));
      if (!master_wake || w < *master_wake) {
        master_wake = w;
        push({w, 0, Kind::kMasterWake, 0, 0, 0, 0});
      }
    }
    if (out.finished) done = true;
  }

  void master_receive(std::uint32_t n, Message m) {
    const TimePoint t = clock.now();
    if (const auto* hello = std::get_if<msg::Hello>(&m)) {
      auto id = master->check_hello(*hello);
      if (!id) {
        // Refused: answer on that connection alone.
        SimNode& sn = *nodes[n];
        sn.master_gen = sn.gen;
        std::int64_t tx = std::max(tx_free, now());
        master_send({config::NodeId{n}, msg::Refuse{id.error().message}}, tx);
        tx_free = tx;
        sn.master_gen.reset();
        return;
      }
      nodes[n]->master_gen = nodes[n]->gen;
      apply(master->on_joined(*id, t));
      return;
    }
    apply(master->on_message(config::NodeId{n}, m, t));
  }

  // --- tree relays ---------------------------------------------------------

  void tree_ready(std::uint32_t vertex, Batch items,
                  std::int64_t t) {
    if (items.empty()) return;
    const auto* first = std::get_if<msg::Ready>(&queue.peek(items.front().second));
    const std::int64_t frame = first ? first->frame.value : 0;
    auto& rf = relays[vertex][frame];
    const bool first_arrival = rf.seen == 0;
    rf.seen += items.size();
    if (rf.forwarded) {
      forward_up(vertex, std::move(items), t);
    } else {
      for (auto& [node, slot] : items) {
        rf.batch.push_back(node);
        rf.slots.push_back(slot);
      }
      if (rf.seen >= tree.subtree_size(vertex)) {
        flush_relay(vertex, frame, t);
      } else if (first_arrival) {
        const auto timeout = std::chrono::milliseconds(config.sync.barrier_timeout_ms) / 2;
        push({t + to_ns(timeout), 0, Kind::kRelayTimeout, vertex, 0, frame, 0});
      }
    }
    // Old frames cannot come back: keep the map small.
    while (relays[vertex].size() > 4) relays[vertex].erase(relays[vertex].begin());
  }

  void flush_relay(std::uint32_t vertex, std::int64_t frame, std::int64_t t) {
    auto it = relays[vertex].find(frame);
    if (it == relays[vertex].end() || it->second.forwarded) return;
    auto& rf = it->second;
    rf.forwarded = true;
    Batch items;
    for (std::size_t i = 0; i < rf.batch.size(); ++i) items.push_back({rf.batch[i], rf.slots[i]});
    rf.batch.clear();
    rf.slots.clear();
    forward_up(vertex, std::move(items), t);
  }

  void forward_up(std::uint32_t vertex, Batch items,
                  std::int64_t t) {
    const std::int64_t depart = t + to_ns(options.master_message_cost);
    const auto parent = tree.parent(vertex);
    const std::uint32_t b = queue.store_batch(std::move(items));
    if (parent) {
      push({depart + link_delay(), 0, Kind::kTreeReady, static_cast<std::uint32_t>(*parent), 0, 0, b});
    } else {
      push({depart + link_delay(), 0, Kind::kToMaster, vertex, 0, 1, b});  // a = 1: a batch
    }
  }

  void tree_swap(std::uint32_t vertex, std::uint32_t slot, std::int64_t t) {
    const Message m = take(slot);
    std::int64_t tx = t;
    for (const auto c : tree.children(vertex)) {
      tx += to_ns(options.master_message_cost);
      push({tx + link_delay(), 0, Kind::kTreeSwap, static_cast<std::uint32_t>(c), 0, 0, store(m)});
    }
    SimNode& sn = *nodes[vertex];
    if (sn.alive && sn.core && sn.master_gen) apply(vertex, sn.core->on_message(m, sn.clock.to_local(clock.now())));
  }

  // --- the loop ------------------------------------------------------------

  void schedule_faults() {
    const auto& faults = config.simulation.faults;
    for (std::size_t i = 0; i < faults.size(); ++i) {
      const std::int64_t at = static_cast<std::int64_t>(std::llround(faults[i].at_s * 1e9));
      push({std::max<std::int64_t>(0, at), 0, Kind::kFault, faults[i].node.value, 0, static_cast<std::int64_t>(i), 0});
    }
  }

  void fault(std::size_t index) {
    const auto& f = config.simulation.faults[index];
    const std::uint32_t n = f.node.value;
    SimNode& sn = *nodes[n];
    const std::int64_t dur = static_cast<std::int64_t>(std::llround(f.duration_s * 1e9));
    switch (f.kind) {
      case config::FaultKind::kCrash:
        event(n, "crashed", "scripted crash");
        crash(n);
        break;
      case config::FaultKind::kRestart:
        event(n, "crashed", "scripted crash; restarts after " + std::to_string(f.duration_s) + " s");
        crash(n);
        push({now() + dur, 0, Kind::kNodeConnect, n, 0, 1, 0});
        break;
      case config::FaultKind::kStall:
        event(n, "stalled", "process frozen for " + std::to_string(f.duration_s) + " s");
        sn.stalled_until = std::max(sn.stalled_until, now() + dur);
        break;
      case config::FaultKind::kClockStep:
        event(n, "clock_step", "PC clock stepped by " + std::to_string(f.step_ms) + " ms");
        sn.clock.step(ms(f.step_ms));
        break;
    }
  }

  // A frozen process does nothing until it thaws; what it would have done waits.
  bool deferred(const Ev& e) {
    SimNode& sn = *nodes[e.node];
    if (e.t >= sn.stalled_until) return false;
    Ev later = e;
    later.t = sn.stalled_until;
    push(later);
    return true;
  }

  void deliver_to_master(const Ev& e) {
    if (e.a == 1) {
      auto items = queue.take_batch(e.slot);
      for (auto& [node, slot] : items) {
        Message m = take(slot);
        if (!done && nodes[node]->master_gen) master_receive(node, std::move(m));
      }
      return;
    }
    Message m = take(e.slot);
    SimNode& sn = *nodes[e.node];
    const bool is_hello = std::holds_alternative<msg::Hello>(m);
    if (is_hello ? e.gen == sn.gen : sn.master_gen == e.gen) master_receive(e.node, std::move(m));
  }

  void handle(const Ev& e) {
    switch (e.kind) {
      case Kind::kToMaster:
        // The master's interface handles one message at a time, in arrival order.
        inbox.push_back(e);
        if (!take_scheduled) {
          take_scheduled = true;
          push({std::max(e.t, rx_free), 0, Kind::kMasterTake, 0, 0, 0, 0});
        }
        return;
      case Kind::kMasterTake: {
        take_scheduled = false;
        if (inbox.empty()) return;
        const Ev m = inbox.front();
        inbox.pop_front();
        rx_free = e.t + to_ns(options.master_message_cost);
        if (!inbox.empty()) {
          take_scheduled = true;
          push({std::max(inbox.front().t, rx_free), 0, Kind::kMasterTake, 0, 0, 0, 0});
        }
        deliver_to_master(m);
        return;
      }
      case Kind::kDisconnect: {
        SimNode& sn = *nodes[e.node];
        if (!sn.master_gen || *sn.master_gen + 1 != e.gen) return;
        sn.master_gen.reset();
        apply(master->on_disconnected(config::NodeId{e.node}, clock.now()));
        return;
      }
      case Kind::kToNode: {
        SimNode& sn = *nodes[e.node];
        if (!sn.alive || sn.gen != e.gen) {
          queue.discard(e.slot);
          return;
        }
        if (deferred(e)) return;
        const Message m = take(e.slot);
        apply(e.node, sn.core->on_message(m, sn.clock.to_local(clock.now())));
        return;
      }
      case Kind::kTreeSwap:
        tree_swap(e.node, e.slot, e.t);
        return;
      case Kind::kTreeReady: {
        auto items = queue.take_batch(e.slot);
        tree_ready(e.node, std::move(items), e.t);
        return;
      }
      case Kind::kRelayTimeout:
        flush_relay(e.node, e.a, e.t);
        return;
      case Kind::kNodeWake:
      case Kind::kNodeRendered:
      case Kind::kNodePresent: {
        SimNode& sn = *nodes[e.node];
        if (!sn.alive || sn.gen != e.gen || !sn.core) return;
        if (deferred(e)) return;
        const TimePoint local = sn.clock.to_local(clock.now());
        if (e.kind == Kind::kNodeWake) {
          if (sn.wake_pending && *sn.wake_pending <= e.t) sn.wake_pending.reset();
          apply(e.node, sn.core->on_wake(local));
        } else if (e.kind == Kind::kNodeRendered) {
          apply(e.node, sn.core->on_rendered(FrameNumber{e.a}, local, sn.render_cost_ms));
        } else {
          apply(e.node, sn.core->on_presented(FrameNumber{e.a}, sn.submitted_local, local));
        }
        return;
      }
      case Kind::kNodeConnect:
        if (e.a == 1) event(e.node, "restarted", "the process starts again and rejoins");
        connect(e.node);
        return;
      case Kind::kMasterWake:
        if (master_wake && *master_wake <= e.t) master_wake.reset();
        apply(master->on_tick(clock.now()));
        return;
      case Kind::kFault:
        fault(static_cast<std::size_t>(e.a));
        return;
      case Kind::kFlush:
        sink->on_flush(clock.now());
        push({e.t + 1'000'000'000, 0, Kind::kFlush, 0, 0, 0, 0});
        return;
    }
  }

  SimResult run(RecordSink& out) {
    sink = &out;
    const double period_s = 1.0 / config.display.refresh_hz;
    const double span_s = options.frames ? static_cast<double>(*options.frames) * period_s * 4.0
                                         : (options.seconds ? *options.seconds * 2.0 : 600.0);
    const std::int64_t limit = options.max_true_time
                                   ? to_ns(*options.max_true_time)
                                   : static_cast<std::int64_t>(std::llround((span_s + 60.0) * 1e9));
    for (std::uint32_t n = 0; n < nodes.size(); ++n) push({0, 0, Kind::kNodeConnect, n, 0, 0, 0});
    schedule_faults();
    push({1'000'000'000, 0, Kind::kFlush, 0, 0, 0, 0});
    while (!done && !queue.empty()) {
      const Ev e = queue.top();
      if (e.t > limit) break;
      queue.pop();
      clock.set(from_ns(e.t));
      ++processed;
      handle(e);
    }
    const bool ended = done;
    if (!done) apply(master->finish(clock.now(), "simulation time limit reached"));
    SimResult r;
    r.events_processed = processed;
    r.end_true = clock.now();
    r.frames_released = master->frames_released();
    r.finished = ended;
    r.node_names = names();
    sink->on_flush(clock.now());
    return r;
  }

  std::vector<std::string> names() const {
    std::vector<std::string> v;
    for (const auto& n : config.nodes) v.push_back(n.name);
    return v;
  }
};

Simulator::Simulator(const config::Config& config, SimOptions options)
    : impl_(std::make_unique<Impl>(config, std::move(options))) {}
Simulator::~Simulator() = default;
const config::Config& Simulator::config() const { return impl_->config; }
std::vector<std::string> Simulator::node_names() const { return impl_->names(); }
SimResult Simulator::run(RecordSink& sink) { return impl_->run(sink); }

}  // namespace wallsync::sync::sim
