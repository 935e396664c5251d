#include "sync/sim/simulator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sim_test_util.h"

namespace wallsync::sync::sim {
namespace {

using testing::make_config;

RecordCollector run(const config::Config& c, SimOptions o, SimResult* result = nullptr) {
  RecordCollector rc;
  Simulator sim(c, o);
  const SimResult r = sim.run(rc);
  if (result) *result = r;
  return rc;
}

double mean_of(const std::vector<NodeFrameRecord>& rs, double NodeFrameRecord::*field, std::size_t skip) {
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t i = skip; i < rs.size(); ++i) {
    sum += rs[i].*field;
    ++n;
  }
  return n ? sum / static_cast<double>(n) : 0.0;
}

TEST(SimulatorTest, VsyncQuantizationPresentsEveryOtherRefreshAt60HzWith22msRender) {
  auto c = make_config(1, 60.0, 22.0);
  SimOptions o;
  o.frames = 120;
  SimResult r;
  const auto rc = run(c, o, &r);
  EXPECT_TRUE(r.finished);
  ASSERT_EQ(rc.frames.size(), 120u);
  const double period_ms = 1000.0 / 60.0;
  for (std::size_t i = 1; i < rc.frames.size(); ++i) {
    const auto& f = rc.frames[i];
    EXPECT_NEAR(f.ms_between_presents, 2.0 * period_ms, 0.05) << "frame " << i;
    EXPECT_EQ(f.retrace - rc.frames[i - 1].retrace, 2) << "frame " << i;
    EXPECT_EQ(f.missed_retraces, 0);
  }
  // 2·16.667 − 22 = 11.33 ms from render end to the retrace, less the barrier round trip.
  const double vsync = mean_of(rc.frames, &NodeFrameRecord::ms_vsync_wait, 1);
  EXPECT_NEAR(vsync, 2.0 * period_ms - 22.0, 0.3);
  EXPECT_NEAR(mean_of(rc.frames, &NodeFrameRecord::ms_render, 0), 22.0, 1e-6);
  EXPECT_LT(mean_of(rc.frames, &NodeFrameRecord::ms_barrier_wait, 0), 0.3);
}

}  // namespace
}  // namespace wallsync::sync::sim
