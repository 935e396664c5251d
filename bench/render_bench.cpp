// Renderer benchmarks on the built-in courtyard scene (llvmpipe or a GPU).
//
// BM_Tile/W/H: one tile of W×H pixels; counters are per-pass GPU ms (timer
// queries, passes serialised so that each pass's time is its own even on
// llvmpipe's deferred rasteriser), total GPU ms and total ms per tile (wall
// time of render(), which ends waiting for the GPU).
// BM_WallTilesVsFull: a 2×2 wall of 960×540 tiles against one 1920×1080
// render of the same wall from one frustum; `overhead` is the sum of the
// four tile render times over the full render's time (per-tile frustum
// culling of instances is what keeps it near 1).
#include <map>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>

#include "config/wall_geometry.h"
#include "render/builtin_scene.h"
#include "render/wall_renderer.h"

namespace wallsync::render {
namespace {

config::Config grid_wall(int rows, int columns, std::uint32_t width_px, std::uint32_t height_px) {
  config::Config c;
  c.display.width_px = width_px;
  c.display.height_px = height_px;
  c.wall.is_grid = true;
  c.wall.rows = rows;
  c.wall.columns = columns;
  c.wall.tile_width_m = 2.0 / columns;  // the same 2 m × 1.125 m wall whatever the split
  c.wall.tile_height_m = 1.125 / rows;
  config::layout_grid(c.wall, c.display);
  return c;
}

std::unique_ptr<WallRenderer> make(const config::Config& c, bool serialize_passes = false) {
  Result<Scene> scene = make_builtin_scene("courtyard");
  WallRendererOptions options;
  options.serialize_passes = serialize_passes;
  Result<std::unique_ptr<WallRenderer>> r = WallRenderer::create(c, std::move(scene).value(), {}, options);
  if (!r) {
    std::fprintf(stderr, "%s\n", r.error().to_string().c_str());
    std::exit(1);
  }
  return std::move(r).value();
}

void BM_Tile(benchmark::State& state) {
  auto r = make(grid_wall(1, 1, static_cast<std::uint32_t>(state.range(0)), static_cast<std::uint32_t>(state.range(1))),
                /*serialize_passes=*/true);
  std::map<std::string, double> pass_ms;
  double total_ms = 0.0, gpu_ms = 0.0;
  double t = 0.0;
  for (auto _ : state) {
    Result<FrameTiming> timing = r->render(t);
    r->swap();
    t += 1.0 / 60.0;
    for (const GpuTime& p : timing->passes) pass_ms[p.pass] += p.ms_gpu;
    total_ms += timing->ms_render;
    gpu_ms += timing->ms_gpu;
  }
  const double n = static_cast<double>(state.iterations());
  for (const auto& [name, ms] : pass_ms) state.counters["gpu_ms_" + name] = ms / n;
  state.counters["gpu_ms_total"] = gpu_ms / n;
  state.counters["ms_per_tile"] = total_ms / n;
}
BENCHMARK(BM_Tile)->Args({960, 540})->Args({1920, 1080})->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_WallTilesVsFull(benchmark::State& state) {
  auto tiles = make(grid_wall(2, 2, 960, 540));
  auto full = make(grid_wall(1, 1, 1920, 1080));
  double tile_ms = 0.0, full_ms = 0.0, tile_gpu = 0.0, full_gpu = 0.0;
  double drawn_tiles = 0.0, drawn_full = 0.0;
  double t = 0.0;
  for (auto _ : state) {
    Result<FrameTiming> a = tiles->render(t);
    Result<FrameTiming> b = full->render(t);
    tiles->swap();
    full->swap();
    t += 1.0 / 60.0;
    tile_ms += a->ms_render;
    full_ms += b->ms_render;
    tile_gpu += a->ms_gpu;
    full_gpu += b->ms_gpu;
    for (const ViewRecord& v : a->views) drawn_tiles += v.instances_drawn;
    for (const ViewRecord& v : b->views) drawn_full += v.instances_drawn;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["ms_2x2_sum"] = tile_ms / n;
  state.counters["ms_full"] = full_ms / n;
  state.counters["overhead"] = tile_ms / full_ms;
  state.counters["gpu_overhead"] = tile_gpu / full_gpu;
  state.counters["instances_2x2"] = drawn_tiles / n;
  state.counters["instances_full"] = drawn_full / n;
}
BENCHMARK(BM_WallTilesVsFull)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);

}  // namespace
}  // namespace wallsync::render

BENCHMARK_MAIN();
