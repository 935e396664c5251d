// Simulator throughput and barrier latency versus node count (issue 3 benchmarks).
//
// Link model for every case: 50 µs one-way latency + uniform(0, 10 µs) jitter,
// no spikes; the master's network interface serialises 1.5 µs per message sent
// or received; in the tree topology every vertex pays the same per message it
// forwards (fan-out 8). Walls are the config-free 60 Hz wall of make_wall with
// render 4 ms ± 0.5 ms, clock drift within ±50 ppm and display drift within ±100 ppm.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <string>
#include <vector>

#include "sync/sim/simulator.h"
#include "sync/percentiles.h"

namespace {

using namespace wallsync;

config::Config make_wall(std::size_t nodes) {
  config::Config c;
  c.cluster.name = "bench";
  c.display.refresh_hz = 60.0;
  for (int i = 0; i < 2; ++i) {
    config::TileConfig t;
    t.name = i == 0 ? "a" : "b";
    c.wall.tiles.push_back(t);
    config::NodeConfig n;
    n.name = t.name;
    n.tiles = {config::TileId{static_cast<std::uint32_t>(i)}};
    n.render_ms = 4.0;
    n.render_jitter_ms = 0.5;
    n.clock_drift_ppm = i == 0 ? -50.0 : 50.0;
    n.display_drift_ppm = i == 0 ? -100.0 : 100.0;
    n.clock_offset_ms = i == 0 ? -200.0 : 300.0;
    n.display_phase_ms = i == 0 ? 0.0 : 16.0;
    c.nodes.push_back(n);
  }
  c.simulation.link_latency_us = 50.0;
  c.simulation.link_jitter_us = 10.0;
  c.simulation.spike_probability = 0.0;
  return sync::sim::scale_config(c, nodes, 1);
}

void run_throughput(benchmark::State& state, std::size_t nodes, double seconds) {
  const auto config = make_wall(nodes);
  sync::sim::SimResult result;
  for (auto _ : state) {
    sync::sim::SimOptions o;
    o.seconds = seconds;
    sync::sim::RecordCollector sink;  // keeps records like a writer's buffers would
    sync::sim::Simulator sim(config, o);
    result = sim.run(sink);
    benchmark::DoNotOptimize(sink.frames.data());
  }
  state.counters["events"] = static_cast<double>(result.events_processed);
  state.counters["events_per_s"] =
      benchmark::Counter(static_cast<double>(result.events_processed), benchmark::Counter::kIsRate);
  state.counters["frames"] = static_cast<double>(result.frames_released);
}

void BM_Sim16Nodes1Hour(benchmark::State& state) { run_throughput(state, 16, 3600.0); }
void BM_Sim1024Nodes60s(benchmark::State& state) { run_throughput(state, 1024, 60.0); }
BENCHMARK(BM_Sim16Nodes1Hour)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_Sim1024Nodes60s)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

// Barrier latency (last Ready at the master -> last node receiving Swap), simulated.
void BM_BarrierLatency(benchmark::State& state, sync::sim::Topology topology) {
  const auto nodes = static_cast<std::size_t>(state.range(0));
  const auto config = make_wall(nodes);
  sync::StreamingStats latency;
  for (auto _ : state) {
    sync::sim::SimOptions o;
    o.frames = 60;
    o.topology = topology;
    o.tree_fanout = 8;
    sync::sim::RecordCollector sink;
    sync::sim::Simulator sim(config, o);
    sim.run(sink);
    for (const auto& c : sink.cluster)
      if (c.barrier_latency_us) latency.add(*c.barrier_latency_us);
  }
  const auto s = latency.summary();
  state.counters["latency_p50_us"] = s.p50;
  state.counters["latency_p99_us"] = s.p99;
  state.counters["latency_max_us"] = s.max;
}
void BM_BarrierLatencyCentral(benchmark::State& state) { BM_BarrierLatency(state, sync::sim::Topology::kCentral); }
void BM_BarrierLatencyTree(benchmark::State& state) { BM_BarrierLatency(state, sync::sim::Topology::kTree); }
BENCHMARK(BM_BarrierLatencyCentral)->RangeMultiplier(4)->Range(2, 4096)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BarrierLatencyTree)->RangeMultiplier(4)->Range(2, 4096)->Iterations(1)->Unit(benchmark::kMillisecond);

// Error against run time (timing.csv) over 10 simulated minutes, 8 nodes, for
// three drift/jitter settings: range(0) = clock drift bound ppm, range(1) =
// display drift bound ppm, range(2) = link jitter us (spikes of 5 ms at 0.1 %
// when jitter >= 500 us). Counters: p99 and max of |error| after the first 30 s.
void BM_TimingErrors(benchmark::State& state) {
  auto base = make_wall(2);
  const double clock_ppm = static_cast<double>(state.range(0));
  const double display_ppm = static_cast<double>(state.range(1));
  base.nodes[0].clock_drift_ppm = -clock_ppm;
  base.nodes[1].clock_drift_ppm = clock_ppm;
  base.nodes[0].display_drift_ppm = -display_ppm;
  base.nodes[1].display_drift_ppm = display_ppm;
  base.simulation.link_jitter_us = static_cast<double>(state.range(2));
  if (state.range(2) >= 500) {
    base.simulation.spike_probability = 0.001;
    base.simulation.spike_ms = 5.0;
  }
  const auto config = sync::sim::scale_config(base, 8, 3);
  sync::StreamingStats offset_us, phase_us;
  for (auto _ : state) {
    sync::sim::SimOptions o;
    o.seconds = 600.0;
    sync::sim::RecordCollector sink;
    sync::sim::Simulator sim(config, o);
    sim.run(sink);
    for (const auto& t : sink.timing) {
      if (t.t_s < 30.0) continue;
      offset_us.add(std::abs(t.clock_offset_error_us));
      phase_us.add(std::abs(t.genlock_phase_error_us));
    }
  }
  const auto off = offset_us.summary();
  const auto ph = phase_us.summary();
  state.counters["offset_p99_us"] = off.p99;
  state.counters["offset_max_us"] = off.max;
  state.counters["phase_p99_us"] = ph.p99;
  state.counters["phase_max_us"] = ph.max;
}
BENCHMARK(BM_TimingErrors)
    ->Args({10, 20, 10})
    ->Args({100, 300, 200})
    ->Args({200, 800, 1000})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
