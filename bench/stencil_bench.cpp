// Stencil-pipeline benchmarks (llvmpipe or a GPU).
//
// BM_StencilPasses/W/H: the courtyard on one W×H tile through the stencil
//   pipeline; counters are each pass's GPU ms (timer queries, passes
//   serialised), the frame's GPU ms and wall ms.
// BM_VolumeMethod/zfail|zpass: three closed casters seen from outside every
//   volume (z-pass is safe there), each method forced: the volume pass's GPU
//   ms, its samples passed (occlusion query) and the pixels the light shaded.
// BM_Culling/culled|forced: the courtyard on a 2×2 wall, the pass graph's
//   culling on, or every pass forced on: frame ms and passes run per frame.
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "config/wall_geometry.h"
#include "render/builtin_scene.h"
#include "render/primitives.h"
#include "render/stencil_pipeline.h"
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
  c.wall.tile_width_m = 2.0 / columns;
  c.wall.tile_height_m = 1.125 / rows;
  config::layout_grid(c.wall, c.display);
  return c;
}

// One tile 1 m in front of `eye` looking at `target`, fov_deg wide.
config::Config look_at(const glm::dvec3& eye, const glm::dvec3& target, double fov_deg,
                       std::uint32_t w, std::uint32_t h) {
  const glm::dvec3 dir = glm::normalize(target - eye);
  const glm::dvec3 right = glm::normalize(glm::cross(dir, glm::dvec3(0, 1, 0)));
  const glm::dvec3 up = glm::cross(right, dir);
  const double hw = std::tan(glm::radians(fov_deg) * 0.5), hh = hw * double(h) / double(w);
  const glm::dvec3 c = eye + dir;
  config::Config cfg;
  cfg.display.width_px = w;
  cfg.display.height_px = h;
  cfg.wall.is_grid = false;
  config::TileConfig t;
  t.name = "t";
  t.pa = c - right * hw - up * hh;
  t.pb = c + right * hw - up * hh;
  t.pc = c - right * hw + up * hh;
  cfg.wall.tiles.push_back(t);
  config::layout_canvas(cfg.wall, cfg.display);
  cfg.viewer.eye_m = eye;
  return cfg;
}

Scene courtyard() {
  Result<Scene> s = make_builtin_scene("courtyard");
  if (!s) std::exit(1);
  return std::move(s).value();
}

Scene three_casters() {
  Scene s;
  s.name = "casters";
  s.meshes.push_back(make_plane("ground", 20.0f));
  s.add_instance(0, glm::mat4(1.0f), Material{});
  s.instances.back().casts_shadows = false;
  s.meshes.push_back(make_box("box", glm::vec3(1.0f)));
  s.add_instance(1, glm::translate(glm::mat4(1.0f), glm::vec3(0.0f, 0.5f, 0.0f)), Material{});
  s.meshes.push_back(make_sphere("sphere", 0.5f, 48, 24));
  s.add_instance(2, glm::translate(glm::mat4(1.0f), glm::vec3(-1.6f, 0.8f, 0.6f)), Material{});
  s.meshes.push_back(make_torus("torus", 0.5f, 0.15f, 48, 24));
  s.add_instance(3, glm::translate(glm::mat4(1.0f), glm::vec3(1.5f, 1.2f, -0.6f)), Material{});
  s.lights.push_back(Light{
      config::LightKind::kPoint, {2.5f, 3.5f, 2.0f}, {0, -1, 0}, glm::vec3(1.0f), 0.8f, true});
  assign_primitive_ids(s);
  return s;
}

struct Rig {
  std::unique_ptr<WallRenderer> renderer;
  std::unique_ptr<StencilPipeline> pipeline;
};

Rig make(const config::Config& c, Scene scene, const StencilOptions& options) {
  WallRendererOptions ro;
  ro.serialize_passes = true;
  Result<std::unique_ptr<WallRenderer>> r = WallRenderer::create(c, std::move(scene), {}, ro);
  if (!r) {
    std::fprintf(stderr, "%s\n", r.error().to_string().c_str());
    std::exit(1);
  }
  Rig rig;
  rig.renderer = std::move(r).value();
  rig.renderer->context().make_current();
  Result<std::unique_ptr<StencilPipeline>> p =
      StencilPipeline::create(rig.renderer->scene(), options);
  if (!p) {
    std::fprintf(stderr, "%s\n", p.error().to_string().c_str());
    std::exit(1);
  }
  rig.pipeline = std::move(p).value();
  rig.renderer->pass_graph() = rig.pipeline->graph();
  return rig;
}

void BM_StencilPasses(benchmark::State& state) {
  Rig rig = make(grid_wall(1, 1, static_cast<std::uint32_t>(state.range(0)),
                           static_cast<std::uint32_t>(state.range(1))),
                 courtyard(), {});
  std::map<std::string, double> pass_ms;
  double gpu_ms = 0.0, wall_ms = 0.0, t = 0.0;
  for (auto _ : state) {
    Result<FrameTiming> timing = rig.renderer->render(t);
    rig.renderer->swap();
    t += 1.0 / 60.0;
    for (const GpuTime& p : timing->passes) pass_ms[p.pass] += p.ms_gpu;
    gpu_ms += timing->ms_gpu;
    wall_ms += timing->ms_render;
    rig.pipeline->take_records();
  }
  const double n = static_cast<double>(state.iterations());
  for (const auto& [name, ms] : pass_ms) state.counters["gpu_ms_" + name] = ms / n;
  state.counters["gpu_ms"] = gpu_ms / n;
  state.counters["frame_ms"] = wall_ms / n;
}
BENCHMARK(BM_StencilPasses)
    ->Args({480, 270})
    ->Args({960, 540})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_VolumeMethod(benchmark::State& state) {
  StencilOptions o;
  o.volume_method = state.range(0) == 0 ? VolumeChoice::kZFail : VolumeChoice::kZPass;
  state.SetLabel(state.range(0) == 0 ? "z-fail" : "z-pass");
  Rig rig = make(look_at({0, 3, 6}, {0, 0.3, 0}, 70, 960, 540), three_casters(), o);
  double volume_ms = 0.0, samples = 0.0, lit = 0.0;
  for (auto _ : state) {
    Result<FrameTiming> timing = rig.renderer->render(0.0);
    for (const GpuTime& p : timing->passes)
      if (p.pass.rfind("shadow_volume", 0) == 0) volume_ms += p.ms_gpu;
    for (const LightPassRecord& r : rig.pipeline->take_records()) {
      samples += static_cast<double>(r.volume_samples);
      lit += static_cast<double>(r.lit_samples);
    }
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["volume_gpu_ms"] = volume_ms / n;
  state.counters["volume_samples_passed"] = samples / n;
  state.counters["lit_pixels"] = lit / n;
  state.counters["tile_pixels"] = 960.0 * 540.0;
}
BENCHMARK(BM_VolumeMethod)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Culling(benchmark::State& state) {
  StencilOptions o;
  o.force_all_passes = state.range(0) == 1;
  state.SetLabel(o.force_all_passes ? "every pass forced" : "culled");
  Rig rig = make(grid_wall(2, 2, 480, 270), courtyard(), o);
  double passes = 0.0, gpu_ms = 0.0, t = 0.0;
  for (auto _ : state) {
    Result<FrameTiming> timing = rig.renderer->render(t);
    rig.renderer->swap();
    t += 1.0 / 60.0;
    for (const ViewRecord& v : timing->views) passes += static_cast<double>(v.passes.size());
    gpu_ms += timing->ms_gpu;
    rig.pipeline->take_records();
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["passes_per_frame"] = passes / n;
  state.counters["gpu_ms"] = gpu_ms / n;
}
BENCHMARK(BM_Culling)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace wallsync::render

BENCHMARK_MAIN();
